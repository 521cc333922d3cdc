// Parent directories and temporary names of result files (atomic_write.hpp).
#include "atomic_write.hpp"

#include <filesystem>

namespace swarm::sim::detail {

// --- Files ------------------------------------------------------------------------------

void EnsureParent(const fs::path& file) {
  const fs::path parent = file.parent_path();
  if (!parent.empty()) fs::create_directories(parent);
}

fs::path TempPath(const fs::path& file) {
  fs::path tmp = file;
  tmp += ".tmp";
  return tmp;
}

}  // namespace swarm::sim::detail
