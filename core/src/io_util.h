// Private helpers shared by the mesh and animation readers/writers: number
// parsing and formatting over memory buffers (std::from_chars/to_chars, no
// iostreams per token, locale independent) and byte-order handling.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace exclone::io_detail {

inline bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

/// A token for an error message: quoted, cut to 40 characters.
inline std::string Quote(std::string_view token) {
  constexpr std::size_t kMax = 40;
  std::string s = "'";
  s.append(token.substr(0, kMax));
  if (token.size() > kMax) s += "...";
  s += "'";
  return s;
}

/// Parses the whole token as a finite double. Accepts a leading '+' (which
/// from_chars does not) and values that underflow to zero/denormals; rejects
/// inf, nan, overflow and trailing garbage.
inline bool ParseDouble(std::string_view token, double* value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') {
    ++first;
    if (first != last && (*first == '+' || *first == '-')) return false;
  }
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ptr != last) return false;
  if (ec == std::errc::result_out_of_range) {
    // from_chars reports underflow and overflow alike; strtod tells them
    // apart (only reached for absurd exponents, so the copy is cheap).
    const std::string copy(first, last);
    *value = std::strtod(copy.c_str(), nullptr);
    return std::isfinite(*value);
  }
  if (ec != std::errc()) return false;
  return std::isfinite(*value);
}

/// Parses the whole token as a (possibly signed) integer.
inline bool ParseInt(std::string_view token, long long* value) {
  const char* first = token.data();
  const char* last = first + token.size();
  if (first != last && *first == '+') ++first;
  if (first == last) return false;
  const auto [ptr, ec] = std::from_chars(first, last, *value);
  return ec == std::errc() && ptr == last;
}

/// Appends `v` with `precision` significant digits (≤ 0: the shortest text
/// that reads back to exactly `v`).
template <typename T>
void AppendNumber(std::string* out, T v, int precision) {
  char buf[64];
  const auto result = precision > 0
                          ? std::to_chars(buf, buf + sizeof(buf), v,
                                          std::chars_format::general, precision)
                          : std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, result.ptr);
}

inline void AppendInt(std::string* out, long long v) {
  char buf[24];
  const auto result = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, result.ptr);
}

inline bool HostIsLittleEndian() {
  const std::uint16_t one = 1;
  unsigned char first_byte;
  std::memcpy(&first_byte, &one, 1);
  return first_byte == 1;
}

/// Reverses the bytes of `size` bytes at `p` in place.
inline void SwapBytes(void* p, std::size_t size) {
  auto* bytes = static_cast<unsigned char*>(p);
  std::reverse(bytes, bytes + size);
}

/// True if some value occurs twice in [first, last). Small polygons are
/// compared pairwise; long ones (possible in hostile files) are sorted so
/// the check stays O(n log n).
inline bool HasRepeat(const int* first, const int* last) {
  const std::size_t n = static_cast<std::size_t>(last - first);
  if (n <= 32) {
    for (const int* a = first; a != last; ++a) {
      for (const int* b = a + 1; b != last; ++b) {
        if (*a == *b) return true;
      }
    }
    return false;
  }
  std::vector<int> sorted(first, last);
  std::sort(sorted.begin(), sorted.end());
  return std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end();
}

/// Lower-case copy (ASCII).
inline std::string ToLower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

}  // namespace exclone::io_detail
