#include "hfsd/pcl/pcd_check.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <string_view>

namespace hfsd {
namespace {

using Data = PcdLayout::Data;

constexpr char kDelimiters[] = " \t\r";  // PCL's tokenizer (pcl::split)
// LZF's largest expansion: a 3-byte back reference writes at most 264 bytes.
constexpr std::uint64_t kLzfMaxExpansion = 88;

// The whitespace-separated tokens of a line, as pcl::split cuts them.
std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while ((i = line.find_first_not_of(kDelimiters, i)) != std::string_view::npos) {
    const std::size_t end = line.find_first_of(kDelimiters, i);
    out.push_back(line.substr(i, end == std::string_view::npos ? std::string_view::npos : end - i));
    if (end == std::string_view::npos) break;
    i = end;
  }
  return out;
}

// A token for a message: at most 24 characters, anything unprintable as '?'.
std::string shown(std::string_view t) {
  std::string s(t.substr(0, 24));
  for (char& c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) c = '?';
  }
  return "'" + s + (t.size() > 24 ? "...'" : "'");
}

// A decimal unsigned integer (digits only) up to `max`.
bool unsignedValue(std::string_view t, std::uint64_t max, std::uint64_t& v) {
  if (t.empty() || t.size() > 20) return false;
  v = 0;
  for (const char c : t) {
    if (c < '0' || c > '9') return false;
    const std::uint64_t d = static_cast<std::uint64_t>(c - '0');
    if (v > (max - d) / 10) return false;
    v = v * 10 + d;
  }
  return true;
}

// A number strtod reads completely (the C locale's syntax; nan and inf included).
bool realValue(std::string_view t, double& v) {
  if (t.empty() || t.size() > 64) return false;
  char buf[65];
  std::memcpy(buf, t.data(), t.size());
  buf[t.size()] = '\0';
  char* end = nullptr;
  v = std::strtod(buf, &end);
  return end == buf + t.size();
}

// Whether an ascii value fits its field (datatype codes of sensor_msgs/PointField).
bool valueFits(std::string_view t, std::uint8_t datatype) {
  if (datatype == 7 || datatype == 8) {
    double v = 0.0;
    if (!realValue(t, v)) return false;
    return datatype == 8 || std::isnan(v) || std::isinf(v) || std::fabs(v) <= FLT_MAX;
  }
  const bool negative = !t.empty() && t[0] == '-';
  const bool is_signed = datatype == 1 || datatype == 3 || datatype == 5;
  if (negative && !is_signed) return false;
  const int bits = datatype <= 2 ? 8 : datatype <= 4 ? 16 : 32;
  const std::uint64_t max =
      is_signed ? (std::uint64_t{1} << (bits - 1)) - (negative ? 0 : 1) : (std::uint64_t{1} << bits) - 1;
  std::uint64_t v = 0;
  return unsignedValue(negative ? t.substr(1) : t, max, v);
}

// PCL's code for a SIZE and TYPE (FLOAT32, INT8, ...); 0 for a pair this reader refuses.
std::uint8_t datatypeOf(std::uint64_t size, char type) {
  switch (type) {
    case 'F':
    case 'f': return size == 4 ? 7 : size == 8 ? 8 : 0;
    case 'I':
    case 'i': return size == 1 ? 1 : size == 2 ? 3 : size == 4 ? 5 : 0;
    case 'U':
    case 'u': return size == 1 ? 2 : size == 2 ? 4 : size == 4 ? 6 : 0;
    default: return 0;
  }
}

// The header keywords in the order PCL writes them; each may appear once, in this order.
enum Keyword { kNone, kFields, kSize, kType, kCount, kWidth, kHeight, kViewpoint, kPoints, kData };
Keyword keywordOf(std::string_view t) {
  static const std::pair<const char*, Keyword> table[] = {
      {"FIELDS", kFields}, {"SIZE", kSize},           {"TYPE", kType},     {"COUNT", kCount}, {"WIDTH", kWidth},
      {"HEIGHT", kHeight}, {"VIEWPOINT", kViewpoint}, {"POINTS", kPoints}, {"DATA", kData}};
  for (const auto& [name, k] : table) {
    if (t == name) return k;
  }
  return kNone;
}

class Lines {
 public:
  Lines(const std::uint8_t* data, std::size_t size) : text_(reinterpret_cast<const char*>(data), size) {}
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t nl = text_.find('\n', pos_);
    newline_ = nl != std::string_view::npos;
    line = text_.substr(pos_, newline_ ? nl - pos_ : std::string_view::npos);
    pos_ = newline_ ? nl + 1 : text_.size();
    ++number_;
    return true;
  }
  std::size_t pos() const { return pos_; }
  void seek(std::size_t pos) { pos_ = pos; }
  bool endedWithNewline() const { return newline_; }
  std::size_t number() const { return number_; }

 private:
  std::string_view text_;
  std::size_t pos_ = 0, number_ = 0;
  bool newline_ = false;
};

struct Header {
  PcdLayout layout;
  std::vector<std::uint64_t> sizes;
  std::uint64_t points = 0;
  bool width = false, height = false, has_count = false;
};

std::string lineProblem(std::size_t line, const std::string& what) {
  return "header line " + std::to_string(line) + ": " + what;
}

// One header line (its tokens, the keyword first) into `h`.
std::string headerLine(Keyword k, const std::vector<std::string_view>& t, std::size_t line, Header& h) {
  PcdLayout& l = h.layout;
  const std::size_t n = t.size() - 1;
  const auto perField = [&](const char* name) -> std::string {
    if (n != l.fields.size()) {
      return lineProblem(line, std::string(name) + " has " + std::to_string(n) + " values for " +
                                   std::to_string(l.fields.size()) + " fields");
    }
    return "";
  };
  std::uint64_t v = 0;
  switch (k) {
    case kFields:
      if (n == 0) return lineProblem(line, "FIELDS names no field");
      for (std::size_t i = 1; i <= n; ++i) l.fields.push_back({std::string(t[i]), 0, 0, 0, 1});
      return "";
    case kSize:
      if (std::string p = perField("SIZE"); !p.empty()) return p;
      for (std::size_t i = 1; i <= n; ++i) {
        if (!unsignedValue(t[i], 8, v) || (v != 1 && v != 2 && v != 4 && v != 8)) {
          return lineProblem(line, "SIZE " + shown(t[i]) + " is not 1, 2, 4 or 8");
        }
        h.sizes.push_back(v);
      }
      return "";
    case kType:
      if (std::string p = perField("TYPE"); !p.empty()) return p;
      for (std::size_t i = 1; i <= n; ++i) {
        const std::uint8_t d = t[i].size() == 1 ? datatypeOf(h.sizes[i - 1], t[i][0]) : 0;
        if (d == 0) {
          return lineProblem(line, "field " + shown(l.fields[i - 1].name) + ": TYPE " + shown(t[i]) + " with SIZE " +
                                       std::to_string(h.sizes[i - 1]) + " is not supported (F 4, F 8, I or U 1, 2, 4)");
        }
        l.fields[i - 1].datatype = d;
        l.fields[i - 1].size = static_cast<std::uint32_t>(h.sizes[i - 1]);
      }
      return "";
    case kCount:
      if (std::string p = perField("COUNT"); !p.empty()) return p;
      for (std::size_t i = 1; i <= n; ++i) {
        if (!unsignedValue(t[i], kPcdMaxPointStep, v) || v == 0) {
          return lineProblem(
              line, "COUNT " + shown(t[i]) + " is not an integer in [1, " + std::to_string(kPcdMaxPointStep) + "]");
        }
        l.fields[i - 1].count = static_cast<std::uint32_t>(v);
      }
      h.has_count = true;
      return "";
    case kWidth:
    case kHeight:
    case kPoints:
      if (n != 1 || !unsignedValue(t[1], std::numeric_limits<std::uint32_t>::max(), v)) {
        return lineProblem(line, std::string(t[0]) + " needs one integer in [0, 4294967295]" +
                                     (n >= 1 ? ", not " + shown(t[1]) : std::string()));
      }
      if (k == kWidth) l.width = static_cast<std::uint32_t>(v), h.width = true;
      if (k == kHeight) l.height = static_cast<std::uint32_t>(v), h.height = true;
      if (k == kPoints) h.points = v;
      return "";
    case kViewpoint: {
      double x = 0.0;
      bool ok = n == 7;
      for (std::size_t i = 1; ok && i <= n; ++i) ok = realValue(t[i], x) && std::isfinite(x);
      return ok ? "" : lineProblem(line, "VIEWPOINT needs 7 numbers (tx ty tz qw qx qy qz)");
    }
    case kData:
      if (n == 1 && t[1] == "ascii")
        l.data = Data::Ascii;
      else if (n == 1 && t[1] == "binary")
        l.data = Data::Binary;
      else if (n == 1 && t[1] == "binary_compressed")
        l.data = Data::BinaryCompressed;
      else
        return lineProblem(line, "DATA must be ascii, binary or binary_compressed");
      return "";
    case kNone: break;
  }
  return "";
}

// The header, up to and including the DATA line.
std::string parseHeader(Lines& lines, Header& h) {
  Keyword last = kNone;
  std::string_view line;
  while (lines.next(line)) {
    if (line.empty()) continue;
    const std::vector<std::string_view> t = tokens(line);
    if (t.empty()) return lineProblem(lines.number(), "blank (spaces only)");  // PCL would end the header here
    if (t[0][0] == '#' || t[0] == "VERSION") continue;
    const Keyword k = keywordOf(t[0]);
    if (k == kNone) {
      return lines.number() == 1 ? "not a PCD file (it starts with " + shown(t[0]) + ")"
                                 : lineProblem(lines.number(), "unknown keyword " + shown(t[0]));
    }
    if (k <= last) {
      return lineProblem(lines.number(),
                         std::string(t[0]) + (k == last ? " given twice" : " out of order") +
                             " (expected FIELDS SIZE TYPE [COUNT] [WIDTH] [HEIGHT] [VIEWPOINT] POINTS DATA)");
    }
    if (k > kFields && h.layout.fields.empty())
      return lineProblem(lines.number(), std::string(t[0]) + " before FIELDS");
    if (k >= kType && h.sizes.empty()) return "no SIZE line before " + std::string(t[0]);
    if (k > kType && h.layout.fields[0].datatype == 0) return "no TYPE line before " + std::string(t[0]);
    if (k == kData && last != kPoints) return "no POINTS line";
    if (std::string p = headerLine(k, t, lines.number(), h); !p.empty()) return p;
    last = k;
    if (k == kData) {
      if (!lines.endedWithNewline()) return "the DATA line does not end with a newline";
      return "";
    }
  }
  if (last == kNone) return "no PCD header (no FIELDS line)";
  return "no DATA line (header only, or cut short after " + std::to_string(lines.number()) + " lines)";
}

// After the DATA line PCL's header reader reads on while lines look like comments; a line
// that then reads as a header keyword would change the header it returns.
std::string pclReadsOn(Lines lines) {
  std::string_view line;
  while (lines.next(line)) {
    if (line.empty()) continue;
    std::size_t i = 0;
    while (i < line.size() && std::strchr(" \t\n\v\f\r", line[i]) != nullptr) ++i;
    const std::string_view word = line.substr(i);
    if (word.empty()) return "";
    if (word[0] == '#' || word.rfind("VERSION", 0) == 0) continue;
    for (const char* k :
         {"FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"}) {
      if (word.rfind(k, 0) == 0) return "the data after the DATA line reads as a header line to PCL";
    }
    return "";
  }
  return "";
}

std::string asciiBody(Lines lines, const PcdLayout& l, std::uint64_t points) {
  std::uint64_t values = 0;
  for (const PcdLayout::Field& f : l.fields) values += f.count;
  std::uint64_t read = 0;
  std::string_view line;
  while (read < points && lines.next(line)) {
    if (line.empty()) continue;
    const std::vector<std::string_view> t = tokens(line);
    const std::string where = "line " + std::to_string(lines.number()) + " (point " + std::to_string(read + 1) + "): ";
    if (t.size() != values) {
      return where + std::to_string(t.size()) + " values, the fields need " + std::to_string(values);
    }
    std::size_t k = 0;
    for (const PcdLayout::Field& f : l.fields) {
      for (std::uint32_t c = 0; c < f.count; ++c, ++k) {
        if (f.name != "_" && !valueFits(t[k], f.datatype)) {
          return where + shown(t[k]) + " is not a valid value of field " + shown(f.name);
        }
      }
    }
    ++read;
  }
  if (read < points) {
    return "truncated: the header declares " + std::to_string(points) + " points, the ascii data holds " +
           std::to_string(read);
  }
  return "";
}

std::string binaryBody(const std::uint8_t* data, std::size_t size, const PcdLayout& l, std::uint64_t bytes) {
  const std::uint64_t left = size - l.data_offset;
  if (l.data == Data::Binary) {
    if (bytes > left) {
      return "truncated: " + std::to_string(l.points()) + " points of " + std::to_string(l.point_step) +
             " bytes need " + std::to_string(bytes) + " bytes of data, the file has " + std::to_string(left);
    }
    return "";
  }
  if (left < 8) return "truncated: binary_compressed data without its two sizes";
  std::uint32_t compressed = 0, uncompressed = 0;
  std::memcpy(&compressed, data + l.data_offset, 4);
  std::memcpy(&uncompressed, data + l.data_offset + 4, 4);
  if (compressed > left - 8) {
    return "truncated: " + std::to_string(compressed) + " compressed bytes declared, the file has " +
           std::to_string(left - 8);
  }
  if (uncompressed != bytes) {
    return "binary_compressed data of " + std::to_string(uncompressed) + " bytes, but " + std::to_string(l.points()) +
           " points of " + std::to_string(l.point_step) + " bytes are " + std::to_string(bytes);
  }
  if (uncompressed > kLzfMaxExpansion * compressed) {
    return std::to_string(compressed) + " compressed bytes cannot hold " + std::to_string(uncompressed) +
           " (LZF expands at most " + std::to_string(kLzfMaxExpansion) + " times)";
  }
  return "";
}

}  // namespace

std::string checkPcd(const std::uint8_t* data, std::size_t size, PcdLayout* layout) {
  if (size == 0) return "empty file";
  Lines lines(data, size);
  Header h;
  if (std::string p = parseHeader(lines, h); !p.empty()) return p;
  PcdLayout& l = h.layout;
  l.data_offset = lines.pos();

  // Offsets as PCL lays them out: packed in header order.
  std::uint64_t step = 0;
  for (PcdLayout::Field& f : l.fields) {
    f.offset = static_cast<std::uint32_t>(step);
    step += static_cast<std::uint64_t>(f.size) * (h.has_count ? f.count : 1);
    if (!h.has_count) f.count = 1;
    if (step > kPcdMaxPointStep) {
      return "points of more than " + std::to_string(kPcdMaxPointStep) + " bytes (SIZE x COUNT) are not supported";
    }
  }
  l.point_step = static_cast<std::uint32_t>(step);

  // WIDTH, HEIGHT and POINTS as PCL completes them.
  if (!h.width && !h.height) l.width = static_cast<std::uint32_t>(h.points);
  if (!h.height) l.height = 1;
  if (h.height && !h.width) return "HEIGHT given without WIDTH";
  if (l.points() != h.points) {
    return "WIDTH " + std::to_string(l.width) + " x HEIGHT " + std::to_string(l.height) + " is not POINTS " +
           std::to_string(h.points);
  }
  if (static_cast<std::uint64_t>(l.width) * l.point_step > std::numeric_limits<std::uint32_t>::max()) {
    return "a row of " + std::to_string(l.width) + " points of " + std::to_string(l.point_step) + " bytes exceeds 4 GB";
  }
  const std::uint64_t bytes = h.points * l.point_step;
  Lines body = lines;
  if (std::string p = pclReadsOn(body); !p.empty()) return p;
  if (std::string p = l.data == Data::Ascii ? asciiBody(body, l, h.points) : binaryBody(data, size, l, bytes);
      !p.empty()) {
    return p;
  }
  if (layout != nullptr) *layout = std::move(l);
  return "";
}

std::string readFileBytes(const std::string& path, std::vector<std::uint8_t>& bytes) {
  bytes.clear();
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return errno == ENOENT ? "no such file" : std::string("cannot stat: ") + std::strerror(errno);
  }
  if (S_ISDIR(st.st_mode)) return "is a directory";
  if (!S_ISREG(st.st_mode)) return "not a regular file";
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::string("cannot open: ") + std::strerror(errno);
  std::string problem;
  try {
    bytes.resize(static_cast<std::size_t>(st.st_size));
  } catch (const std::bad_alloc&) {
    problem = "too large to read (" + std::to_string(st.st_size) + " bytes)";
  }
  std::size_t got = 0;
  while (problem.empty() && got < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + got, bytes.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) problem = std::string("read error: ") + std::strerror(errno);
    if (n == 0) problem = "read " + std::to_string(got) + " of " + std::to_string(bytes.size()) + " bytes";
    if (n > 0) got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (!problem.empty()) bytes.clear();
  return problem;
}

std::string checkPcdFile(const std::string& path) {
  std::vector<std::uint8_t> bytes;
  if (std::string p = readFileBytes(path, bytes); !p.empty()) return p;
  return checkPcd(bytes.data(), bytes.size());
}

}  // namespace hfsd
