// C3D header and parameter section (FORMAT_NOTES.md §1–§4, §8).
// Every count and offset read from the file is checked against the bytes
// that are really there before it is used, so a lying file yields an IoError
// that says where it lies instead of a huge allocation or a read past the end.
#include "exclone/capture/c3d.h"
#include "exclone/core/errors.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "c3d_internal.h"

namespace exclone::capture {
namespace {

constexpr std::size_t kBlockSize = 512;
// A 2-D char array holds at most 255 strings; arrays with more dimensions
// and a zero first dimension could claim 255^6 empty strings, so cap it.
constexpr std::size_t kMaxStrings = 1 << 16;

bool EqualsNoCase(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::toupper(static_cast<unsigned char>(a[i])) !=
        std::toupper(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
}

std::string TrimRight(std::string s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
  return s;
}

[[noreturn]] void Fail(const std::string& name,
                       std::size_t offset,
                       const std::string& what) {
  std::ostringstream os;
  os << name << ": byte offset " << offset << ": " << what;
  throw IoError(os.str());
}

}  // namespace

const char* ToString(C3dProcessor processor) {
  switch (processor) {
    case C3dProcessor::kIntel:
      return "intel";
    case C3dProcessor::kDec:
      return "dec";
    case C3dProcessor::kMips:
      return "mips";
  }
  return "unknown";
}

namespace internal {

float DecodeFloat(const std::uint8_t* p, C3dProcessor processor) {
  std::uint8_t b[4] = {0, 0, 0, 0};
  switch (processor) {
    case C3dProcessor::kIntel:
      std::memcpy(b, p, 4);
      break;
    case C3dProcessor::kMips:
      b[0] = p[3], b[1] = p[2], b[2] = p[1], b[3] = p[0];
      break;
    case C3dProcessor::kDec:
      // VAX F float: 16-bit words high/low swapped and exponent bias 2
      // higher than IEEE (FORMAT_NOTES §6): swap the words, divide by 4.
      if (p[0] == 0 && p[1] == 0 && p[2] == 0 && p[3] == 0) return 0.0f;
      b[0] = p[2], b[1] = p[3], b[2] = p[0], b[3] = p[1];
      {
        float f;
        std::memcpy(&f, b, 4);
        return f * 0.25f;
      }
  }
  float f;
  std::memcpy(&f, b, 4);
  return f;
}

}  // namespace internal

std::size_t C3dParameter::NumElements() const {
  std::size_t n = 1;
  for (int d : dims) n *= static_cast<std::size_t>(d);
  return n;
}

std::optional<double> C3dParameter::Number(std::size_t i) const {
  if (type == C3dType::kFloat) {
    if (i < floats.size()) return floats[i];
    return std::nullopt;
  }
  if (type == C3dType::kChar || i >= ints.size()) return std::nullopt;
  return ints[i];
}

std::optional<std::int64_t> C3dParameter::Unsigned(std::size_t i) const {
  if (type == C3dType::kFloat) {
    if (i >= floats.size() || !(floats[i] >= 0) || floats[i] > 4.0e9f)
      return std::nullopt;
    return static_cast<std::int64_t>(std::lround(floats[i]));
  }
  if (type == C3dType::kChar || i >= ints.size()) return std::nullopt;
  if (type == C3dType::kByte) return ints[i] & 0xFF;
  return ints[i] & 0xFFFF;
}

std::vector<double> C3dParameter::Numbers() const {
  std::vector<double> out;
  if (type == C3dType::kFloat) {
    out.assign(floats.begin(), floats.end());
  } else if (type != C3dType::kChar) {
    out.assign(ints.begin(), ints.end());
  }
  return out;
}

std::vector<std::string> C3dParameter::Strings() const {
  std::vector<std::string> out;
  if (type != C3dType::kChar) return out;
  if (dims.size() <= 1) {
    out.push_back(TrimRight(chars));
    return out;
  }
  const std::size_t len = static_cast<std::size_t>(dims[0]);
  std::size_t count = 1;
  for (std::size_t k = 1; k < dims.size(); ++k) {
    count *= static_cast<std::size_t>(dims[k]);
    count = std::min(count, kMaxStrings);
  }
  out.reserve(count);
  for (std::size_t s = 0; s < count; ++s) {
    if (len == 0 || (s + 1) * len > chars.size()) {
      out.emplace_back();
    } else {
      out.push_back(TrimRight(chars.substr(s * len, len)));
    }
  }
  return out;
}

const C3dParameter* C3dGroup::Find(const std::string& parameter) const {
  for (const C3dParameter& p : parameters) {
    if (EqualsNoCase(p.name, parameter)) return &p;
  }
  return nullptr;
}

const C3dGroup* C3dParameters::FindGroup(const std::string& group) const {
  for (const C3dGroup& g : groups) {
    if (EqualsNoCase(g.name, group)) return &g;
  }
  return nullptr;
}

const C3dParameter* C3dParameters::Find(const std::string& group,
                                        const std::string& parameter) const {
  // Duplicate group names exist (two PROCESSING groups in bigparlove.c3d):
  // look in each of them.
  for (const C3dGroup& g : groups) {
    if (!EqualsNoCase(g.name, group)) continue;
    if (const C3dParameter* p = g.Find(parameter)) return p;
  }
  return nullptr;
}

namespace {

class ByteView {
 public:
  ByteView(const std::uint8_t* data, std::size_t size, C3dProcessor proc)
      : data_(data), size_(size), proc_(proc) {}
  std::uint16_t U16(std::size_t off) const {
    const std::uint8_t* p = data_ + off;
    return proc_ == C3dProcessor::kMips
               ? static_cast<std::uint16_t>(p[0] << 8 | p[1])
               : static_cast<std::uint16_t>(p[1] << 8 | p[0]);
  }
  std::int16_t I16(std::size_t off) const {
    return static_cast<std::int16_t>(U16(off));
  }
  float F32(std::size_t off) const {
    return internal::DecodeFloat(data_ + off, proc_);
  }
  std::uint8_t U8(std::size_t off) const { return data_[off]; }
  const char* Chars(std::size_t off) const {
    return reinterpret_cast<const char*>(data_ + off);
  }
  std::int8_t I8(std::size_t off) const {
    return static_cast<std::int8_t>(data_[off]);
  }
  std::size_t size() const { return size_; }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  C3dProcessor proc_;
};

void ParseHeader(const ByteView& v, C3dHeader* h) {
  for (int w = 0; w < 256; ++w) h->words[w] = v.U16(2 * w);
  h->parameter_block = v.U8(0);
  h->key = v.U8(1);
  h->num_points = v.U16(2);
  h->analog_values_per_frame = v.U16(4);
  h->first_frame = v.U16(6);
  h->last_frame = v.U16(8);
  h->max_interpolation_gap = v.U16(10);
  h->scale = v.F32(12);
  h->data_start = v.U16(16);
  h->analog_samples_per_frame = v.U16(18);
  h->frame_rate = v.F32(20);
  h->event_label_key = v.U16(298);
  h->num_events = v.U16(300);
  for (int e = 0; e < 18; ++e) {
    h->event_times[e] = v.F32(304 + 4 * e);
    h->event_status[e] = v.U8(376 + e);
    std::string label;
    for (int c = 0; c < 4; ++c) {
      const char ch = static_cast<char>(v.U8(396 + 4 * e + c));
      label.push_back(ch);
    }
    h->event_labels[e] = TrimRight(label);
  }
}

bool IsNameByte(std::uint8_t c) { return c >= 0x20 && c < 0x7F; }

std::string Describe(const C3dParameters& params,
                     int group_id,
                     const std::string& parameter) {
  std::string group = "group id " + std::to_string(group_id);
  for (const C3dGroup& g : params.groups) {
    if (g.id == group_id && !g.name.empty()) group = "group " + g.name;
  }
  return parameter.empty() ? group : group + ", parameter " + parameter;
}

C3dGroup& GroupById(C3dParameters* params, int id) {
  for (C3dGroup& g : params->groups) {
    if (g.id == id) return g;
  }
  params->groups.emplace_back();
  params->groups.back().id = id;
  return params->groups.back();
}

// Walks the records from `begin` up to `end` (exclusive).
void ParseRecords(const ByteView& v,
                  std::size_t begin,
                  std::size_t end,
                  const std::string& name,
                  C3dParameters* params,
                  std::vector<C3dParameter>* pending_out,
                  std::vector<std::string>* warnings) {
  std::vector<C3dParameter>& pending = *pending_out;
  std::string previous = "(first record)";
  std::size_t i = begin;
  while (i + 2 <= end) {
    const int name_len_raw = v.I8(i);
    const int id = v.I8(i + 1);
    if (name_len_raw == 0) break;  // no more records
    const std::size_t name_len =
        static_cast<std::size_t>(std::abs(name_len_raw));
    if (id == 0) {
      Fail(name, i,
           "corrupt parameter section: record with group id 0 after " +
               previous);
    }
    if (i + 2 + name_len + 2 > end) {
      Fail(name, i,
           "corrupt parameter section: record (" +
               Describe(*params, std::abs(id), "") + ") after " + previous +
               " runs past the end of the parameter section at byte " +
               std::to_string(end));
    }
    std::string rec_name;
    rec_name.reserve(name_len);
    for (std::size_t k = 0; k < name_len; ++k) {
      const std::uint8_t c = v.U8(i + 2 + k);
      if (!IsNameByte(c)) {
        Fail(name, i,
             "corrupt parameter section: " +
                 std::string(id < 0 ? "group" : "parameter") +
                 " record with a non-text name (byte " + std::to_string(c) +
                 ", " + Describe(*params, std::abs(id), "") + ") after " +
                 previous);
      }
      rec_name.push_back(static_cast<char>(c));
    }
    rec_name = TrimRight(rec_name);
    const std::size_t offset_pos = i + 2 + name_len;
    const std::size_t offset = v.U16(offset_pos);
    const bool last = offset == 0;
    std::size_t next = offset_pos + offset;
    std::size_t j = offset_pos + 2;
    const std::string where =
        id < 0 ? "group " + rec_name : Describe(*params, id, rec_name);
    auto need = [&](std::size_t bytes, const char* what) {
      if (j + bytes > end) {
        Fail(name, j,
             std::string("corrupt parameter section: ") + what + " of " +
                 where +
                 " runs past the end of the parameter section at "
                 "byte " +
                 std::to_string(end));
      }
    };
    if (id < 0) {
      C3dGroup& g = GroupById(params, -id);
      g.name = rec_name;
      g.locked = name_len_raw < 0;
      g.file_offset = i;
      ++params->num_group_records;
      need(1, "description length");
      const std::size_t desc_len = v.U8(j++);
      need(desc_len, "description");
      g.description.assign(v.Chars(j), desc_len);
      j += desc_len;
    } else {
      C3dParameter p;
      p.name = rec_name;
      p.locked = name_len_raw < 0;
      p.group_id = id;
      p.file_offset = i;
      need(2, "type and dimension count");
      const int type = v.I8(j);
      const int ndims = v.U8(j + 1);
      j += 2;
      if (type != -1 && type != 1 && type != 2 && type != 4) {
        Fail(name, j - 2,
             "corrupt parameter section: " + where + " has type " +
                 std::to_string(type) + " (expected -1, 1, 2 or 4)");
      }
      if (ndims > 7) {
        Fail(name, j - 1,
             "corrupt parameter section: " + where + " has " +
                 std::to_string(ndims) + " dimensions (at most 7)");
      }
      p.type = static_cast<C3dType>(type);
      need(static_cast<std::size_t>(ndims), "dimensions");
      for (int d = 0; d < ndims; ++d) p.dims.push_back(v.U8(j + d));
      j += ndims;
      const std::size_t count = p.NumElements();  // ≤ 255^7, no overflow
      const std::size_t elem = static_cast<std::size_t>(std::abs(type));
      if (count > (end - std::min(end, j)) / elem) {
        Fail(name, j,
             "corrupt parameter section: data of " + where + " (" +
                 std::to_string(count) +
                 " elements) runs past the end of "
                 "the parameter section at byte " +
                 std::to_string(end));
      }
      switch (p.type) {
        case C3dType::kChar:
          p.chars.assign(v.Chars(j), count);
          break;
        case C3dType::kByte:
          p.ints.resize(count);
          for (std::size_t k = 0; k < count; ++k) p.ints[k] = v.I8(j + k);
          break;
        case C3dType::kInt16:
          p.ints.resize(count);
          for (std::size_t k = 0; k < count; ++k) p.ints[k] = v.I16(j + 2 * k);
          break;
        case C3dType::kFloat:
          p.floats.resize(count);
          for (std::size_t k = 0; k < count; ++k)
            p.floats[k] = v.F32(j + 4 * k);
          break;
      }
      j += count * elem;
      // The description is optional in practice: some writers end the
      // record right after the data (offset says so).
      if (j < end && (last || j < next)) {
        const std::size_t desc_len = v.U8(j++);
        if (j + desc_len <= end) {
          p.description.assign(v.Chars(j), desc_len);
          j += desc_len;
        }
      }
      pending.push_back(std::move(p));
    }
    previous = where + " (record at byte " + std::to_string(i) + ")";
    if (last) break;
    if (next < j) {
      warnings->push_back(name + ": byte offset " + std::to_string(i) +
                          ": the offset of " + where +
                          " points inside its own record; following it");
    }
    if (next > end) {
      warnings->push_back(name + ": byte offset " + std::to_string(i) +
                          ": the offset of " + where +
                          " points past the parameter section; treating it "
                          "as the last record");
      break;
    }
    i = next;
  }
}

}  // namespace

C3dFile ParseC3dParameters(const std::uint8_t* data,
                           std::size_t size,
                           const std::string& name,
                           bool recover) {
  C3dFile file;
  file.path = name;
  file.file_size = size;
  if (size < kBlockSize) {
    Fail(name, 0,
         "not a C3D file: " + std::to_string(size) +
             " bytes, shorter than the 512-byte header");
  }
  if (data[1] != 0x50) {
    Fail(name, 1,
         "not a C3D file: byte 1 is " + std::to_string(data[1]) +
             ", expected 80 (0x50)");
  }
  const std::size_t parameter_block = data[0];
  if (parameter_block < 2) {
    Fail(name, 0,
         "corrupt header: parameter section at block " +
             std::to_string(parameter_block) + " (must be 2 or later)");
  }
  const std::size_t p0 = (parameter_block - 1) * kBlockSize;
  if (p0 + 4 > size) {
    Fail(name, 0,
         "parameter section at block " + std::to_string(parameter_block) +
             " (byte " + std::to_string(p0) + ") lies past the end of the " +
             std::to_string(size) + "-byte file");
  }
  const int proc = data[p0 + 3];
  if (proc < 84 || proc > 86) {
    Fail(name, p0 + 3,
         "unknown processor type " + std::to_string(proc) +
             " (expected 84 Intel, 85 DEC or 86 MIPS)");
  }
  file.processor = static_cast<C3dProcessor>(proc);
  file.parameter_block_count = data[p0 + 2];
  const ByteView v(data, size, file.processor);
  ParseHeader(v, &file.header);

  // The block-count byte can be wrong (Dance.c3d), so the walk is bounded by
  // DATA_START when the data follows the parameters, else by the file size.
  std::size_t end = size;
  const std::size_t ds = file.header.data_start;
  if (ds > parameter_block) end = std::min(size, (ds - 1) * kBlockSize);
  std::vector<C3dParameter> pending;
  try {
    ParseRecords(v, p0 + 4, end, name, &file.parameters, &pending,
                 &file.warnings);
  } catch (const IoError& e) {
    if (!recover) throw;
    file.warnings.push_back(std::string(e.what()) +
                            "; keeping the records before it");
  }
  for (C3dParameter& p : pending) {
    GroupById(&file.parameters, p.group_id).parameters.push_back(std::move(p));
  }
  return file;
}

}  // namespace exclone::capture
