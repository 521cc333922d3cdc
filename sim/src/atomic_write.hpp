// Private to sim/src: result files are written atomically (a temporary file, then a rename).
#pragma once

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace swarm::sim::detail {

namespace fs = std::filesystem;

// --- Files ------------------------------------------------------------------------------

void EnsureParent(const fs::path& file);

fs::path TempPath(const fs::path& file);

/// Writes through `fill(std::ostream&)` into file.tmp, then renames it over file, so a reader
/// never sees a half-written file.
template <class Fill>
void WriteAtomically(const fs::path& file, Fill&& fill) {
  EnsureParent(file);
  const fs::path tmp = TempPath(file);
  try {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open " + tmp.string() + " for writing");
    fill(out);
    out.close();
    if (!out) throw std::runtime_error("write failed: " + tmp.string());
    fs::rename(tmp, file);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

}  // namespace swarm::sim::detail
