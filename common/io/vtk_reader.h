// VTK legacy reader (POLYDATA points only; ParaView and libpointmatcher write it):
// docs/formats/vtk.md.
#pragma once

#include <memory>
#include <string_view>

#include "io/reader.h"
#include "io/source.h"

namespace pw::io {

// True when `head` (the first bytes of a file) starts like a VTK legacy file.
bool LooksLikeVtk(std::string_view head);
core::Result<std::unique_ptr<PointReader>> OpenVtkReader(std::unique_ptr<Source> src);

}  // namespace pw::io
