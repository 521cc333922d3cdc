#include "swarm/server/storage.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstring>

namespace swarm::server {

std::string_view ToString(StorageStatus::State s) {
  switch (s) {
    case StorageStatus::State::kOk:
      return "ok";
    case StorageStatus::State::kFull:
      return "full";
    case StorageStatus::State::kReadOnly:
      return "read_only";
    case StorageStatus::State::kError:
      return "error";
  }
  return "error";
}

std::string StorageErrorCode(StorageStatus::State s) { return "storage_" + std::string(ToString(s)); }

StorageStatus::State StateOfErrno(int err) {
  switch (err) {
    case ENOSPC:
    case EDQUOT:
      return StorageStatus::State::kFull;
    case EROFS:
      return StorageStatus::State::kReadOnly;
    default:
      return StorageStatus::State::kError;
  }
}

namespace {

std::string Describe(StorageStatus::State st, const std::filesystem::path& dir, int err,
                     const std::optional<std::uint64_t>& free) {
  const std::string d = "the data directory " + dir.string();
  const std::string why = err != 0 ? std::string(" (") + std::strerror(err) + ")" : "";
  switch (st) {
    case StorageStatus::State::kOk:
      return "";
    case StorageStatus::State::kFull:
      return d + " is full" + (free ? " (" + std::to_string(*free) + " bytes free)" : std::string()) + why;
    case StorageStatus::State::kReadOnly:
      return d + " is read-only" + why;
    case StorageStatus::State::kError:
      return d + " cannot be written" + why;
  }
  return d + " cannot be written" + why;
}

}  // namespace

StorageStatus ProbeStorage(const std::filesystem::path& dir, std::uint64_t min_free_bytes) {
  StorageStatus out;
  struct statvfs vfs {};
  if (::statvfs(dir.c_str(), &vfs) != 0) {
    const int err = errno;
    out.state = StorageStatus::State::kError;
    out.message = Describe(out.state, dir, err, std::nullopt);
    return out;
  }
  out.free_bytes = static_cast<std::uint64_t>(vfs.f_bavail) * static_cast<std::uint64_t>(vfs.f_frsize);
  if ((vfs.f_flag & ST_RDONLY) != 0) {
    out.state = StorageStatus::State::kReadOnly;
    out.message = Describe(out.state, dir, 0, out.free_bytes) + " (mounted read-only)";
    return out;
  }
  if (*out.free_bytes < min_free_bytes) {
    out.state = StorageStatus::State::kFull;
    out.message = Describe(out.state, dir, 0, out.free_bytes) + "; the server needs " + std::to_string(min_free_bytes) +
                  " bytes free";
    return out;
  }
  const std::filesystem::path probe = dir / ".storage-probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  int err = 0;
  if (fd < 0) {
    err = errno;
  } else {
    std::array<char, 4096> block{};
    std::size_t done = 0;
    while (done < block.size()) {
      const ssize_t n = ::write(fd, block.data() + done, block.size() - done);
      if (n < 0) {
        if (errno == EINTR) continue;
        err = errno;
        break;
      }
      done += static_cast<std::size_t>(n);
    }
    if (::close(fd) != 0 && err == 0) err = errno;
    ::unlink(probe.c_str());
  }
  if (err != 0) {
    out.state = StateOfErrno(err);
    out.message = Describe(out.state, dir, err, out.free_bytes);
  }
  return out;
}

}  // namespace swarm::server
