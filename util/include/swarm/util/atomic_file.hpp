// Files that readers never see half-written: written to a temporary sibling (FILE.tmp),
// then renamed over FILE (a rename within one directory is atomic on POSIX file systems).
// A failure removes the temporary and leaves FILE as it was.
#pragma once

#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string_view>

namespace swarm::util {

/// The temporary sibling that the functions below write: FILE.tmp.
std::filesystem::path TempPathOf(const std::filesystem::path& file);

/// Creates FILE's parent directories, calls `write(tmp)` to write the temporary (the callee
/// opens it; a writer it leaves open keeps writing to FILE after the rename), then renames
/// it over FILE. On an exception the temporary is removed and the exception passes on.
void ReplaceAtomically(const std::filesystem::path& file,
                       const std::function<void(const std::filesystem::path& tmp)>& write);

/// ReplaceAtomically through a stream: `fill(out)` writes the contents; a failed open or
/// write throws std::runtime_error naming the file.
void WriteAtomically(const std::filesystem::path& file, const std::function<void(std::ostream& out)>& fill);

/// WriteAtomically of a text.
void WriteFileAtomically(const std::filesystem::path& file, std::string_view text);

}  // namespace swarm::util
