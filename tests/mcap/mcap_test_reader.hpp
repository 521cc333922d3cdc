// Test-side MCAP reading for tests/mcap: little-endian field decoding and a walk over the
// records of a byte range, written from the spec (https://mcap.dev/spec) independently of
// the writer's serialization code. Throws std::runtime_error on anything malformed.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace swarm::mcaptest {

/// Reads fields in order from a byte string.
class Fields {
 public:
  explicit Fields(std::string_view b) : b_(b) {}
  template <typename T>
  T Int() {
    Need(sizeof(T));
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) v |= std::uint64_t{static_cast<unsigned char>(b_[at_ + i])} << (8 * i);
    at_ += sizeof(T);
    return static_cast<T>(v);
  }
  std::uint8_t U8() { return Int<std::uint8_t>(); }
  std::uint16_t U16() { return Int<std::uint16_t>(); }
  std::uint32_t U32() { return Int<std::uint32_t>(); }
  std::uint64_t U64() { return Int<std::uint64_t>(); }
  std::string Str() { return Take(U32()); }      ///< String, Bytes (uint32), Map, Array
  std::string Bytes64() { return Take(U64()); }  ///< Bytes with a uint64 length
  std::string Rest() { return Take(b_.size() - at_); }
  std::string Take(std::uint64_t n) {
    Need(n);
    std::string s(b_.substr(at_, n));
    at_ += n;
    return s;
  }
  [[nodiscard]] bool done() const { return at_ == b_.size(); }
  [[nodiscard]] std::size_t at() const { return at_; }

 private:
  void Need(std::uint64_t n) const {
    if (n > b_.size() - at_) throw std::runtime_error("mcaptest: field past the end");
  }
  std::string_view b_;
  std::size_t at_ = 0;
};

struct RawRecord {
  std::uint8_t opcode = 0;
  std::uint64_t offset = 0;  ///< of the opcode, relative to the walked range's base
  std::uint64_t length = 0;  ///< whole record, opcode included
  std::string content;
};

/// The records in b (no magic), with offsets counted from `base`.
inline std::vector<RawRecord> Records(std::string_view b, std::uint64_t base = 0) {
  std::vector<RawRecord> out;
  Fields f(b);
  while (!f.done()) {
    RawRecord r;
    r.offset = base + f.at();
    r.opcode = f.U8();
    const std::uint64_t n = f.U64();
    r.content = f.Take(n);
    r.length = 1 + 8 + n;
    out.push_back(std::move(r));
  }
  return out;
}

/// CRC-32 (zlib's), bit by bit: an implementation independent of the writer's table.
inline std::uint32_t BitCrc32(std::string_view b) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (const char ch : b) {
    c ^= static_cast<unsigned char>(ch);
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320U & (0U - (c & 1U)));
  }
  return ~c;
}

/// A test-side encoder of fields, for expected bytes.
class Bytes {
 public:
  template <typename T>
  Bytes& Int(T v) {
    for (std::size_t i = 0; i < sizeof(T); ++i) s_.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
    return *this;
  }
  Bytes& U8(std::uint8_t v) { return Int(v); }
  Bytes& U16(std::uint16_t v) { return Int(v); }
  Bytes& U32(std::uint32_t v) { return Int(v); }
  Bytes& U64(std::uint64_t v) { return Int(v); }
  Bytes& Str(std::string_view v) {
    U32(static_cast<std::uint32_t>(v.size()));
    s_.append(v);
    return *this;
  }
  Bytes& Raw(std::string_view v) {
    s_.append(v);
    return *this;
  }
  /// The record opcode, length, content.
  [[nodiscard]] std::string Record(std::uint8_t opcode) const {
    Bytes r;
    r.U8(opcode).U64(s_.size()).Raw(s_);
    return r.s_;
  }
  [[nodiscard]] const std::string& str() const { return s_; }

 private:
  std::string s_;
};

}  // namespace swarm::mcaptest
