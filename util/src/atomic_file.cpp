// Atomic file replacement (atomic_file.hpp).
#include "swarm/util/atomic_file.hpp"

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace swarm::util {

namespace fs = std::filesystem;

fs::path TempPathOf(const fs::path& file) {
  fs::path tmp = file;
  tmp += ".tmp";
  return tmp;
}

void ReplaceAtomically(const fs::path& file, const std::function<void(const fs::path& tmp)>& write) {
  if (const fs::path parent = file.parent_path(); !parent.empty()) fs::create_directories(parent);
  const fs::path tmp = TempPathOf(file);
  try {
    write(tmp);
    fs::rename(tmp, file);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void WriteAtomically(const fs::path& file, const std::function<void(std::ostream& out)>& fill) {
  ReplaceAtomically(file, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot open '" + tmp.string() + "' for writing");
    fill(out);
    out.close();
    if (!out) throw std::runtime_error("write failed: '" + tmp.string() + "'");
  });
}

void WriteFileAtomically(const fs::path& file, std::string_view text) {
  WriteAtomically(file, [&](std::ostream& out) { out.write(text.data(), static_cast<std::streamsize>(text.size())); });
}

}  // namespace swarm::util
