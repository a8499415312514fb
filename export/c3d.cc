#include "export/c3d.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

#include "core/error.h"
#include "core/files.h"

namespace facecap {

namespace {

constexpr int kBlock = 512;
constexpr int kHeaderKey = 0x50;
constexpr int kIntelProcessor = 84;  // 83 + 1
constexpr int kEventLabelKey = 0x3039;
constexpr int kMaxLabel = 32;
constexpr int kMaxDescription = 80;
constexpr int kStringsPerParameter = 255;  // a dimension is one byte

// Little-endian (Intel) encoding into a byte buffer.
class Bytes {
 public:
  void U8(int v) { data_.push_back(static_cast<uint8_t>(v & 0xff)); }
  void I8(int v) { U8(v); }
  void I16(int v) {
    U8(v);
    U8(v >> 8);
  }
  void F32(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    for (int i = 0; i < 4; ++i) U8(static_cast<int>(u >> (8 * i)));
  }
  void Text(const std::string& s) { data_.insert(data_.end(), s.begin(), s.end()); }
  void PadTo(size_t size) { data_.resize(size, 0); }
  void SetI16(size_t at, int v) {
    data_[at] = static_cast<uint8_t>(v & 0xff);
    data_[at + 1] = static_cast<uint8_t>((v >> 8) & 0xff);
  }
  size_t size() const { return data_.size(); }
  const std::vector<uint8_t>& data() const { return data_; }
  void Append(const std::vector<uint8_t>& more) {
    data_.insert(data_.end(), more.begin(), more.end());
  }

 private:
  std::vector<uint8_t> data_;
};

int ReadI16(const uint8_t* p) { return static_cast<int16_t>(p[0] | (p[1] << 8)); }
int ReadU16(const uint8_t* p) { return p[0] | (p[1] << 8); }
float ReadF32(const uint8_t* p) {
  const uint32_t u =
      uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

std::string Padded(const std::string& s, size_t length) {
  std::string out = s;
  out.resize(length, ' ');
  return out;
}

std::string Trimmed(const std::string& s) {
  const size_t end = s.find_last_not_of(" \0", std::string::npos, 2);
  return end == std::string::npos ? std::string() : s.substr(0, end + 1);
}

// The parameter section as groups and parameters, serialized as the user guide describes.
class ParameterWriter {
 public:
  void Group(int id, const std::string& name, const std::string& description) {
    Begin(name, -id);
    const size_t offset_at = out_.size();
    out_.I16(0);
    out_.U8(static_cast<int>(description.size()));
    out_.Text(description);
    Finish(offset_at);
  }
  void Int(int group, const std::string& name, const std::vector<int>& values, bool scalar,
           const std::string& description) {
    std::vector<uint8_t> data;
    for (int v : values) {
      data.push_back(static_cast<uint8_t>(v & 0xff));
      data.push_back(static_cast<uint8_t>((v >> 8) & 0xff));
    }
    Parameter(group, name, 2, scalar ? std::vector<int>{} : std::vector<int>{int(values.size())},
              data, description);
  }
  void Float(int group, const std::string& name, float value, const std::string& description) {
    Bytes b;
    b.F32(value);
    Parameter(group, name, 4, {}, b.data(), description);
  }
  void String(int group, const std::string& name, const std::string& value,
              const std::string& description) {
    Parameter(group, name, -1, {int(value.size())},
              std::vector<uint8_t>(value.begin(), value.end()), description);
  }
  void Strings(int group, const std::string& name, const std::vector<std::string>& values,
               int length, const std::string& description) {
    std::vector<uint8_t> data;
    for (const auto& v : values) {
      const std::string p = Padded(v, size_t(length));
      data.insert(data.end(), p.begin(), p.end());
    }
    Parameter(group, name, -1, {length, int(values.size())}, data, description);
  }
  // The section with its four-byte header, padded to whole blocks; the last record's offset is 0.
  std::vector<uint8_t> Section(int* num_blocks) {
    if (last_offset_at_ != size_t(-1)) out_.SetI16(last_offset_at_, 0);
    Bytes section;
    const size_t total = 4 + out_.size();
    *num_blocks = static_cast<int>((total + kBlock - 1) / kBlock);
    if (*num_blocks > 255) {
      throw InvalidInput("the C3D parameter section needs " + std::to_string(*num_blocks) +
                         " blocks, more than the 255 its header can count: fewer points");
    }
    section.U8(1);
    section.U8(kHeaderKey);
    section.U8(*num_blocks);
    section.U8(kIntelProcessor);
    section.Append(out_.data());
    section.PadTo(size_t(*num_blocks) * kBlock);
    return section.data();
  }

 private:
  void Begin(const std::string& name, int id) {
    out_.I8(static_cast<int>(name.size()));
    out_.I8(id);
    out_.Text(name);
  }
  void Finish(size_t offset_at) {
    const size_t offset = out_.size() - offset_at;
    if (offset > 32767) throw InvalidInput("a C3D parameter is larger than 32 KB");
    out_.SetI16(offset_at, static_cast<int>(offset));
    last_offset_at_ = offset_at;
  }
  void Parameter(int group, const std::string& name, int type, const std::vector<int>& dims,
                 const std::vector<uint8_t>& data, const std::string& description) {
    Begin(name, group);
    const size_t offset_at = out_.size();
    out_.I16(0);
    out_.I8(type);
    out_.U8(static_cast<int>(dims.size()));
    for (int d : dims) out_.U8(d);
    out_.Append(data);
    out_.U8(static_cast<int>(description.size()));
    out_.Text(description);
    Finish(offset_at);
  }

  Bytes out_;
  size_t last_offset_at_ = size_t(-1);
};

constexpr int kPoint = 1, kAnalog = 2, kTrial = 3, kManufacturer = 4;

}  // namespace

void MarkerTrajectories::Check() const {
  if (labels.empty()) throw InvalidInput("no points to write to C3D");
  if (labels.size() > 65535) {
    throw InvalidInput(std::to_string(labels.size()) + " points: C3D counts at most 65535");
  }
  std::set<std::string> seen;
  for (const auto& l : labels) {
    if (l.empty() || l.size() > kMaxLabel) {
      throw InvalidInput("C3D label '" + l + "' must have 1 to 32 characters");
    }
    if (!seen.insert(l).second) throw InvalidInput("C3D label '" + l + "' appears twice");
  }
  if (!descriptions.empty() && descriptions.size() != labels.size()) {
    throw InvalidInput("C3D descriptions: " + std::to_string(descriptions.size()) + " for " +
                       std::to_string(labels.size()) + " points");
  }
  for (const auto& d : descriptions) {
    if (d.size() > kMaxDescription) {
      throw InvalidInput("C3D description '" + d + "' is longer than 80 characters");
    }
  }
  if (units.empty() || units.size() > 32)
    throw InvalidInput("C3D units must have 1 to 32 characters");
  if (!(frame_rate > 0) || !std::isfinite(frame_rate)) {
    throw InvalidInput("C3D frame rate must be positive, not " + FormatNumber(frame_rate));
  }
  if (num_frames < 1) throw InvalidInput("no frames to write to C3D");
  if (first_frame < 1 || first_frame + num_frames - 1 > 65535) {
    throw InvalidInput("C3D frames " + std::to_string(first_frame) + ".." +
                       std::to_string(first_frame + num_frames - 1) +
                       " do not fit the header's 16-bit frame numbers (1..65535)");
  }
  if (xyz.size() != size_t(num_frames) * labels.size() * 3) {
    throw InvalidInput("C3D data: " + std::to_string(xyz.size()) + " coordinates for " +
                       std::to_string(num_frames) + " frames of " + std::to_string(labels.size()) +
                       " points");
  }
}

void WriteC3d(const std::string& path, const MarkerTrajectories& t) {
  t.Check();
  const int n = t.num_points();
  const float scale = -1.0f;  // negative: float data (its magnitude scales the residuals)

  // POINT:DATA_START is only known once the section's size is: write it with a placeholder of
  // the same size, then again with the value.
  auto build = [&](int data_start, int* blocks) {
    ParameterWriter p;
    p.Group(kPoint, "POINT", "3D point parameters");
    p.Int(kPoint, "USED", {n}, true, "Number of 3D points per frame");
    p.Int(kPoint, "FRAMES", {t.num_frames}, true, "Number of 3D frames");
    p.Float(kPoint, "SCALE", scale, "Negative: floating-point data");
    p.Float(kPoint, "RATE", t.frame_rate, "3D frame rate, Hz");
    p.Int(kPoint, "DATA_START", {data_start}, true, "First block of 3D data");
    p.String(kPoint, "UNITS", t.units, "Units of the 3D data");
    int label_length = 1, description_length = 1;
    for (const auto& l : t.labels) label_length = std::max<int>(label_length, int(l.size()));
    for (const auto& d : t.descriptions) {
      description_length = std::max<int>(description_length, int(d.size()));
    }
    for (int begin = 0, chunk = 0; begin < n; begin += kStringsPerParameter, ++chunk) {
      const int end = std::min(n, begin + kStringsPerParameter);
      const std::string suffix = chunk == 0 ? "" : std::to_string(chunk + 1);
      p.Strings(kPoint, "LABELS" + suffix,
                std::vector<std::string>(t.labels.begin() + begin, t.labels.begin() + end),
                label_length, "Point labels");
      std::vector<std::string> descriptions(size_t(end - begin), "");
      if (!t.descriptions.empty()) {
        descriptions.assign(t.descriptions.begin() + begin, t.descriptions.begin() + end);
      }
      p.Strings(kPoint, "DESCRIPTIONS" + suffix, descriptions, description_length,
                "Point descriptions");
    }
    p.Group(kAnalog, "ANALOG", "Analog data parameters");
    p.Int(kAnalog, "USED", {0}, true, "Number of analog channels");
    p.Float(kAnalog, "RATE", 0.0f, "Analog sample rate, Hz");
    p.Group(kTrial, "TRIAL", "Trial parameters");
    const int last = t.first_frame + t.num_frames - 1;
    p.Int(kTrial, "ACTUAL_START_FIELD", {t.first_frame & 0xffff, t.first_frame >> 16}, false,
          "First frame (low word, high word)");
    p.Int(kTrial, "ACTUAL_END_FIELD", {last & 0xffff, last >> 16}, false,
          "Last frame (low word, high word)");
    p.Float(kTrial, "CAMERA_RATE", t.frame_rate, "Frame rate, Hz");
    p.Group(kManufacturer, "MANUFACTURER", "Software that wrote the file");
    p.String(kManufacturer, "COMPANY", "facecap", "");
    p.String(kManufacturer, "SOFTWARE", "facecap export", "");
    return p.Section(blocks);
  };
  int blocks = 0;
  build(0, &blocks);
  const int data_start = 2 + blocks;
  std::vector<uint8_t> section = build(data_start, &blocks);
  if (2 + blocks != data_start) throw InvalidInput("C3D parameter section changed size");

  Bytes header;
  header.U8(2);
  header.U8(kHeaderKey);
  header.I16(n);
  header.I16(0);  // analog measurements per frame
  header.I16(t.first_frame);
  header.I16(t.first_frame + t.num_frames - 1);
  header.I16(0);  // maximum interpolation gap
  header.F32(scale);
  header.I16(data_start);
  header.I16(0);  // analog samples per 3D frame
  header.F32(t.frame_rate);
  header.PadTo(2 * 147);       // words 13-147 reserved
  header.I16(0);               // word 148: no label and range section
  header.I16(0);               // word 149
  header.I16(kEventLabelKey);  // word 150: 4-character event labels
  header.I16(0);               // word 151: no events
  header.PadTo(kBlock);

  Bytes data;
  for (int f = 0; f < t.num_frames; ++f) {
    for (int i = 0; i < n; ++i) {
      const float* p = &t.xyz[(size_t(f) * n + i) * 3];
      const bool valid = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      for (int c = 0; c < 3; ++c) data.F32(valid ? p[c] : 0.0f);
      data.F32(valid ? 0.0f : -1.0f);
    }
  }
  data.PadTo((data.size() + kBlock - 1) / kBlock * kBlock);

  AtomicFile out(path);
  out.Write(header.data().data(), header.size());
  out.Write(section.data(), section.size());
  out.Write(data.data().data(), data.size());
  out.Commit();
}

std::vector<std::string> C3dParameter::Strings() const {
  std::vector<std::string> out;
  if (type != -1 || dimensions.empty()) return out;
  const size_t length = size_t(dimensions[0]);
  if (length == 0) return out;
  for (size_t at = 0; at + length <= data.size(); at += length) {
    out.push_back(Trimmed(std::string(data.begin() + long(at), data.begin() + long(at + length))));
  }
  return out;
}

std::string C3dParameter::String() const {
  if (type != -1) return "";
  return Trimmed(std::string(data.begin(), data.end()));
}

std::vector<int> C3dParameter::Ints() const {
  std::vector<int> out;
  if (type == 2) {
    for (size_t at = 0; at + 2 <= data.size(); at += 2) out.push_back(ReadI16(&data[at]));
  } else if (type == 1) {
    for (uint8_t b : data) out.push_back(static_cast<int8_t>(b));
  }
  return out;
}

std::vector<float> C3dParameter::Floats() const {
  std::vector<float> out;
  if (type != 4) return out;
  for (size_t at = 0; at + 4 <= data.size(); at += 4) out.push_back(ReadF32(&data[at]));
  return out;
}

const C3dParameter& C3dFile::Parameter(const std::string& name) const {
  const auto it = parameters.find(name);
  if (it == parameters.end()) throw InvalidInput("the C3D file has no parameter " + name);
  return it->second;
}

C3dFile ReadC3d(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path);
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  auto bad = [&](const std::string& what) { return InvalidInput(path + ": " + what); };
  if (bytes.size() < kBlock) throw IoError(path + " is truncated: no C3D header block");
  const uint8_t* h = bytes.data();
  C3dFile c;
  c.parameter_block = h[0];
  c.header_key = h[1];
  if (c.header_key != kHeaderKey) throw bad("not a C3D file (header key is not 0x50)");
  c.num_points = ReadU16(h + 2);
  c.analog_per_frame = ReadU16(h + 4);
  c.first_frame = ReadU16(h + 6);
  c.last_frame = ReadU16(h + 8);
  c.max_gap = ReadU16(h + 10);
  c.scale = ReadF32(h + 12);
  c.data_start = ReadU16(h + 16);
  c.analog_samples = ReadU16(h + 18);
  c.frame_rate = ReadF32(h + 20);
  c.event_label_key = ReadU16(h + 2 * 149);

  const size_t section_at = size_t(std::max(1, c.parameter_block) - 1) * kBlock;
  if (bytes.size() < section_at + 4) throw IoError(path + " is truncated: no parameter section");
  const uint8_t* s = bytes.data() + section_at;
  for (int i = 0; i < 4; ++i) c.parameter_bytes[i] = s[i];
  if (s[3] != kIntelProcessor) {
    throw bad("processor type " + std::to_string(s[3]) + ": only Intel (84) files are read");
  }
  const size_t section_end = std::min(bytes.size(), section_at + size_t(s[2]) * kBlock);
  std::map<int, std::string> groups;
  struct Pending {
    int group;
    std::string name;
    C3dParameter parameter;
  };
  std::vector<Pending> pending;
  size_t at = section_at + 4;
  while (at + 2 <= section_end) {
    const int name_length = std::abs(static_cast<int8_t>(bytes[at]));
    const int id = static_cast<int8_t>(bytes[at + 1]);
    if (name_length == 0 || id == 0) break;
    if (at + 2 + size_t(name_length) + 2 > section_end) throw bad("parameter section overruns");
    const std::string name(bytes.begin() + long(at + 2),
                           bytes.begin() + long(at + 2 + name_length));
    const size_t offset_at = at + 2 + size_t(name_length);
    const int offset = ReadI16(&bytes[offset_at]);
    size_t p = offset_at + 2;
    auto need = [&](size_t count) {
      if (p + count > section_end) throw bad("parameter " + name + " overruns the section");
    };
    if (id < 0) {
      need(1);
      const size_t length = bytes[p];
      need(1 + length);
      groups[-id] = name;
      c.group_descriptions[name] =
          std::string(bytes.begin() + long(p + 1), bytes.begin() + long(p + 1 + length));
    } else {
      C3dParameter param;
      need(2);
      param.type = static_cast<int8_t>(bytes[p]);
      const int dims = bytes[p + 1];
      p += 2;
      if (dims > 7)
        throw bad("parameter " + name + " has " + std::to_string(dims) + " dimensions (at most 7)");
      if (param.type != -1 && param.type != 1 && param.type != 2 && param.type != 4) {
        throw bad("parameter " + name + " has the type " + std::to_string(param.type) +
                  " (-1, 1, 2 or 4)");
      }
      need(size_t(dims));
      size_t count = 1;
      for (int d = 0; d < dims; ++d) {
        param.dimensions.push_back(bytes[p + size_t(d)]);
        count *= bytes[p + size_t(d)];
      }
      p += size_t(dims);
      const size_t size = count * size_t(std::abs(param.type));
      need(size + 1);
      param.data.assign(bytes.begin() + long(p), bytes.begin() + long(p + size));
      p += size;
      const size_t length = bytes[p];
      need(1 + length);
      param.description =
          std::string(bytes.begin() + long(p + 1), bytes.begin() + long(p + 1 + length));
      pending.push_back({id, name, std::move(param)});
    }
    if (offset == 0) break;
    // The next parameter must lie after this one: an offset that points back (or at itself)
    // would make the walk go round for ever.
    const long next = static_cast<long>(offset_at) + offset;
    if (next <= static_cast<long>(at)) {
      throw bad("parameter " + name + " points back to offset " + std::to_string(next) +
                " (parameters are chained forward)");
    }
    at = static_cast<size_t>(next);
  }
  for (auto& p : pending) {
    const auto g = groups.find(p.group);
    if (g == groups.end()) throw bad("parameter " + p.name + " belongs to no group");
    c.parameters[g->second + ":" + p.name] = std::move(p.parameter);
  }

  // Points: the parameters where present, else the header.
  MarkerTrajectories& t = c.points;
  // One whole number of a parameter (type 1 or 2, at least one value), as the reader needs it.
  auto whole = [&](const std::string& key) {
    const C3dParameter& param = c.Parameter(key);
    const std::vector<int> values = param.Ints();
    if (values.empty()) throw bad("parameter " + key + " has no value");
    return param.type == 2 ? ReadU16(param.data.data()) : static_cast<int>(param.data[0]);
  };
  auto real = [&](const std::string& key, float fallback) {
    const C3dParameter& param = c.Parameter(key);
    if (param.type != 4) throw bad("parameter " + key + " is not a float");
    const std::vector<float> values = param.Floats();
    return values.empty() ? fallback : values[0];
  };
  int n = c.num_points;
  if (c.HasParameter("POINT:USED")) n = whole("POINT:USED");
  float scale = c.scale;
  if (c.HasParameter("POINT:SCALE")) scale = real("POINT:SCALE", scale);
  if (!std::isfinite(scale)) throw bad("the point scale is not a finite number");
  int data_start = c.data_start;
  if (c.HasParameter("POINT:DATA_START")) data_start = whole("POINT:DATA_START");
  t.frame_rate = c.frame_rate;
  if (c.HasParameter("POINT:RATE")) t.frame_rate = real("POINT:RATE", t.frame_rate);
  if (!(t.frame_rate > 0) || !std::isfinite(t.frame_rate)) {
    throw bad("the frame rate is " + FormatNumber(t.frame_rate) + " (a positive number is needed)");
  }
  if (c.HasParameter("POINT:UNITS")) t.units = c.Parameter("POINT:UNITS").String();
  for (int chunk = 0;; ++chunk) {
    const std::string suffix = chunk == 0 ? "" : std::to_string(chunk + 1);
    if (!c.HasParameter("POINT:LABELS" + suffix)) break;
    for (auto& l : c.Parameter("POINT:LABELS" + suffix).Strings()) t.labels.push_back(l);
    if (c.HasParameter("POINT:DESCRIPTIONS" + suffix)) {
      for (auto& d : c.Parameter("POINT:DESCRIPTIONS" + suffix).Strings()) {
        t.descriptions.push_back(d);
      }
    }
  }
  t.labels.resize(size_t(n));
  if (!t.descriptions.empty()) t.descriptions.resize(size_t(n));
  t.first_frame = c.first_frame;
  t.num_frames = c.last_frame >= c.first_frame ? c.last_frame - c.first_frame + 1 : 0;
  const bool is_float = scale < 0;
  const size_t word = is_float ? 4 : 2;
  const size_t frame_bytes = word * (size_t(n) * 4 + size_t(c.analog_per_frame));
  const size_t data_at = size_t(std::max(1, data_start) - 1) * kBlock;
  if (bytes.size() < data_at + frame_bytes * size_t(t.num_frames)) {
    throw IoError(path + " is truncated: " + std::to_string(t.num_frames) + " frames of " +
                  std::to_string(n) + " points need " +
                  std::to_string(data_at + frame_bytes * size_t(t.num_frames)) + " bytes, it has " +
                  std::to_string(bytes.size()));
  }
  t.xyz.resize(size_t(t.num_frames) * size_t(n) * 3);
  c.residual_words.resize(size_t(t.num_frames) * size_t(n));
  for (int f = 0; f < t.num_frames; ++f) {
    const uint8_t* frame = bytes.data() + data_at + frame_bytes * size_t(f);
    for (int i = 0; i < n; ++i) {
      const uint8_t* q = frame + word * 4 * size_t(i);
      float v[4];
      for (int k = 0; k < 4; ++k) {
        v[k] = is_float ? ReadF32(q + 4 * k) : float(ReadI16(q + 2 * k)) * (k < 3 ? scale : 1.0f);
      }
      c.residual_words[size_t(f) * size_t(n) + size_t(i)] = v[3];
      for (int k = 0; k < 3; ++k) {
        t.xyz[(size_t(f) * size_t(n) + size_t(i)) * 3 + size_t(k)] =
            v[3] < 0 ? std::nanf("") : v[k];
      }
    }
  }
  return c;
}

}  // namespace facecap
