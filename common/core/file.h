// Whole-file reads and crash-safe whole-file writes, the one implementation every module uses.
#pragma once

#include <cstddef>
#include <initializer_list>
#include <span>
#include <string>
#include <string_view>

#include "core/result.h"

namespace pw::core {

// Reads the whole file; errors name the file and the system's reason.
Result<std::string> ReadWholeFile(const std::string& path);

// Writes `data` to `path` and fsyncs the file (not its directory); no rename.
Status WriteFileDurable(const std::string& path, const void* data, size_t n);

// Fsyncs a directory so that a rename inside it survives a power cut.
Status FsyncDir(const std::string& dir);

// Writes the concatenation of `parts` to "<path>.tmp", fsyncs it, renames it over `path` and
// fsyncs the directory: a reader sees the old file or the new one, never a partial one. On any
// failure (disk full included) the temporary is removed, the old file is left as it was, and the
// error names the file.
Status WriteFileAtomic(const std::string& path, std::span<const std::string_view> parts);
Status WriteFileAtomic(const std::string& path, std::string_view data);
Status WriteFileAtomic(const std::string& path, std::initializer_list<std::string_view> parts);

}  // namespace pw::core
