#include "io/sink.h"

namespace pw::io {

core::Result<std::unique_ptr<Sink>> Sink::Create(const std::string& path) {
  std::unique_ptr<Sink> s(new Sink());
  PW_TRY(s->file_.Open(path));
  return s;
}

}  // namespace pw::io
