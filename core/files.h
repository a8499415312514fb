// Writing files so that an interrupted or failed write never leaves a half-written output:
// write under a temporary name in the same folder, rename when complete.
#pragma once

#include <functional>
#include <string>

namespace facecap {

// A temporary path beside `path` that keeps its extension (writers choose the format by it),
// e.g. "out/mesh.ply" -> "out/.mesh.facecap-tmp-1234.ply".
std::string TemporaryPathFor(const std::string& path);

// Calls write(tmp_path), then renames tmp_path to path. If write throws, the temporary file is
// removed and the exception propagates; an existing file at `path` is left untouched.
// Throws IoError when the folder does not exist or the rename fails.
void WriteAtomically(const std::string& path, const std::function<void(const std::string&)>& write);

// Writes `text` to `path` atomically (WriteAtomically). Throws IoError.
void WriteTextAtomically(const std::string& path, const std::string& text);

// Lowercase extension without the dot ("PLY" -> "ply"); empty when there is none.
std::string FileExtension(const std::string& path);

bool FileExists(const std::string& path);

}  // namespace facecap
