// ITK backend: NRRD, MetaImage and NIfTI through itk::ImageIOBase, which reads any scalar voxel
// type without templating the whole pipeline.
#include <itkImageIOBase.h>
#include <itkImageIORegion.h>
// One source, three backends (libvoxrig_itk_nrrd.so, _meta, _nifti): each is built with the
// one VOXRIG_ITK_<FORMAT> that names its format, so it links only that ITK reader.
#if VOXRIG_ITK_META
#include <itkMetaImageIO.h>
#endif
#if VOXRIG_ITK_NIFTI
#include <itkNiftiImageIO.h>
#endif
#if VOXRIG_ITK_NRRD
#include <itkNrrdImageIO.h>
#endif

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <optional>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/io/itk_io.hpp"
#include "backends.hpp"
#include "itk_util.hpp"

namespace fs = std::filesystem;

namespace voxrig::backend {

namespace {

itk::ImageIOBase::Pointer make_io(VolumeFormat f) {
  switch (f) {
#if VOXRIG_ITK_NRRD
    case VolumeFormat::nrrd:
    case VolumeFormat::nhdr: return itk::NrrdImageIO::New().GetPointer();
#endif
#if VOXRIG_ITK_META
    case VolumeFormat::mha:
    case VolumeFormat::mhd: return itk::MetaImageIO::New().GetPointer();
#endif
#if VOXRIG_ITK_NIFTI
    case VolumeFormat::nifti:
    case VolumeFormat::nifti_gz: return itk::NiftiImageIO::New().GetPointer();
#endif
    default: break;
  }
  throw InvalidArgument("not an ITK format");
}

itk::IOComponentEnum to_itk(VoxelType t) {
  using C = itk::IOComponentEnum;
  switch (t) {
    case VoxelType::u8: return C::UCHAR;
    case VoxelType::i8: return C::CHAR;
    case VoxelType::u16: return C::USHORT;
    case VoxelType::i16: return C::SHORT;
    case VoxelType::u32: return C::UINT;
    case VoxelType::i32: return C::INT;
    case VoxelType::f32: return C::FLOAT;
    case VoxelType::f64: return C::DOUBLE;
  }
  return C::UNKNOWNCOMPONENTTYPE;
}

void* data_of(AnyGrid& g) {
  return std::visit([](auto& x) -> void* { return x.data(); }, g);
}
const void* data_of(const AnyGrid& g) {
  return std::visit([](const auto& x) -> const void* { return x.data(); }, g);
}


// ITK's MetaImage and NIfTI readers accept truncated pixel data silently (they zero-fill or print
// to stderr), and teem formats a whole offending header line into a fixed-size message buffer
// (a 50 MB line aborted the process). So the text headers are scanned here first, with bounded
// lines and checked numbers, and the bytes that are there are checked against what the header
// promises, all before ITK reads anything.
std::uintmax_t file_size_or_zero(const fs::path& p) {
  std::error_code ec;
  const auto n = fs::file_size(p, ec);
  return ec ? 0 : n;
}

[[noreturn]] void truncated(const std::string& p, std::uintmax_t have, std::uintmax_t need) {
  throw InvalidData("'" + p + "': pixel data truncated: " + std::to_string(have) +
                    " bytes where the header promises " + std::to_string(need));
}

// The longest header line passed on to teem (NRRD): teem formats its error messages, which quote
// the offending line or data file path, into a 1025-byte stack buffer with vsprintf (found by
// fuzzing: an unknown field of 990 characters smashed the stack), and its longest message text
// is about 140 characters. MetaIO copies keys and values into 255-character buffers with strcpy,
// so MetaImage lines are held to 255.
constexpr std::size_t kMaxNrrdLine = 512, kMaxNrrdPath = 800, kMaxMetaLine = 255;
constexpr int kMaxMetaDims = 10;  // MetaIO's arrays of per-axis values
constexpr long long kMaxSliceFiles = 1000000;  // more slices than a volume may have (1e6 a side)

// Reads a text header line by line without ever holding more than `max_line` characters of one
// line; `offset()` is where the next line starts.
class HeaderLines {
 public:
  HeaderLines(const fs::path& path, std::size_t max_line = kMaxNrrdLine)
      : f_(path, std::ios::binary), path_(path.string()), max_(max_line) {}
  // The next line (without its '\n' or '\r'); false at the end of the file. `long_line` is set
  // when the line was longer than the limit (its text is then cut).
  bool next(std::string& line, bool& long_line) {
    line.clear();
    long_line = false;
    std::size_t length = 0;
    int c;
    bool any = false;
    while ((c = f_.get()) != EOF) {
      any = true;
      ++offset_;
      if (c == '\n') break;
      if (++length <= max_) line.push_back(char(c));
      else long_line = true;
    }
    if (!line.empty() && line.back() == '\r') line.pop_back();
    ++number_;
    return any;
  }
  std::uintmax_t offset() const { return offset_; }
  int number() const { return number_; }
  [[noreturn]] void too_long() const {
    throw InvalidData("'" + path_ + "': header line " + std::to_string(number_) + " is longer than " +
                      std::to_string(max_) + " characters");
  }

 private:
  std::ifstream f_;
  std::string path_;
  std::size_t max_;
  std::uintmax_t offset_ = 0;
  int number_ = 0;
};

void trim(std::string& x) {
  x.erase(0, x.find_first_not_of(" \t\r"));
  x.erase(x.find_last_not_of(" \t\r") + 1);
}

// A header field that must be a byte count: digits only, no overflow.
// True when all of `s` is one integer of T (std::from_chars), stored in v.
template <class T>
bool whole_number(const std::string& s, T& v) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && end == s.data() + s.size();
}

std::uintmax_t byte_count(const std::string& p, const std::string& key, const std::string& val) {
  std::uintmax_t v = 0;
  if (!whole_number(val, v))
    throw InvalidData("'" + p + "': header field '" + key + "' is '" + val.substr(0, 40) + "', not a byte count");
  return v;
}

// A detached data file named by a header: relative to the header's folder, unless absolute.
fs::path data_file_path(const fs::path& header, const std::string& data_file) {
  return fs::path(data_file).is_absolute() ? fs::path(data_file) : header.parent_path() / data_file;
}

// Size of a detached data file named by a header (data_file_path()).
std::uintmax_t data_file_size(const fs::path& header, const std::string& data_file) {
  const fs::path df = data_file_path(header, data_file);
  std::error_code ec;
  const fs::file_status st = fs::status(df, ec);
  if (!fs::exists(st))
    throw InvalidData("'" + header.string() + "': its data file '" + data_file + "' is missing");
  if (!fs::is_regular_file(st))
    throw InvalidData("'" + header.string() + "': its data file '" + data_file + "' is not a regular file (" +
                      (fs::is_directory(st) ? "a folder" : fs::is_character_file(st) || fs::is_block_file(st) ? "a device" :
                       fs::is_fifo(st) ? "a pipe" : "a special file") + ")");
  return file_size_or_zero(df);
}

// What a MetaImage or NRRD header says about where its samples are.
struct DataPlace {
  bool applies = false;        // a single raw block we can measure
  bool compressed = false;     // MetaImage CompressedData
  std::optional<std::uintmax_t> compressed_size;
  std::string data_file;       // empty: after the header
  std::uintmax_t header_end = 0, skip = 0;
  long long header_size = 0;   // MetaImage HeaderSize as written (-1: the data end the file)
  std::vector<std::string> slice_names;  // a MetaImage slice list (LIST): the files it names
  long long slice_files_needed = 0;      // and how many its DimSize needs
  long long pattern_files = 0;           // how many a slice pattern names
  std::function<std::string(long long)> slice_name;  // a slice pattern: the k-th file's name
};

// A MetaImage slice list "ElementDataFile = PATTERN [MIN [MAX [STEP]]]", checked the way MetaIO
// reads it: it passes PATTERN to sprintf with the slice number, takes the numbers with atoi, and
// divides by STEP (when STEP is left out with MAX given, it is (MAX - MIN) / slices, which is 0 for
// a range shorter than the slices: a division by zero, found by fuzzing). So PATTERN must hold one
// integer conversion and nothing else sprintf reads, the numbers must be integers, and the step at
// least 1. MetaIO splits the value into words at spaces only and copies each word, unbounded, into
// 80 bytes (MET_StringToWordArray: a longer word overran the heap, found by fuzzing), so no word
// may be longer than 79 characters. `val` is the value as MetaIO sees it (up to a NUL byte).
// Returns the number of files MetaIO opens and, through `name`, the k-th one's name (made when
// asked: a header may claim billions of slices, which the dimension check refuses later).
long long check_slice_pattern(const std::string& p, const std::string& val, long long slices,
                              std::function<std::string(long long)>& name) {
  std::vector<std::string> w;
  for (std::size_t i = 0; i < val.size();) {
    if (val[i] == ' ') {
      ++i;
      continue;
    }
    const auto end = std::min(val.find(' ', i), val.size());
    w.push_back(val.substr(i, end - i));
    i = end;
  }
  auto refuse = [&](const std::string& why) {
    std::string m = "'";
    m.append(p).append("': ElementDataFile '");
    for (std::size_t i = 0; i < val.size() && i < 60; ++i)
      m.push_back(std::isprint(static_cast<unsigned char>(val[i])) ? val[i] : '?');
    m.append(val.size() > 60 ? "...' " : "' ").append("is not a slice list: ").append(why);
    throw InvalidData(m);
  };
  for (const auto& x : w)
    if (x.size() > 79)
      refuse("a word of " + std::to_string(x.size()) + " characters (MetaIO copies each word into 80 bytes)");
  if (w.empty() || w.size() > 4) refuse("the form is PATTERN MIN MAX STEP");
  int conversions = 0;
  for (std::size_t i = 0; i < w[0].size(); ++i) {
    if (w[0][i] != '%') continue;
    std::size_t j = i + 1;
    while (j < w[0].size() && std::isdigit(static_cast<unsigned char>(w[0][j]))) ++j;
    if (j >= w[0].size() || (w[0][j] != 'd' && w[0][j] != 'i' && w[0][j] != 'u'))
      refuse("its pattern may hold only one %d (with a width, as %03d)");
    if (j - i > 3) refuse("its %d has a width of more than two digits");  // MetaIO prints it into a fixed buffer
    ++conversions;
    i = j;
  }
  if (conversions != 1) refuse("its pattern must hold exactly one %d");
  std::vector<long long> n;
  for (std::size_t i = 1; i < w.size(); ++i) {
    long long v = 0;
    if (!whole_number(w[i], v) || v < -1000000000 || v > 1000000000)
      refuse(std::string("'").append(w[i], 0, 20).append("' is not a slice number"));
    n.push_back(v);
  }
  if (slices < 1) refuse("DimSize must come before it");
  const long long lo = n.size() >= 1 ? n[0] : 1, hi = n.size() >= 2 ? n[1] : lo + slices - 1;
  const long long step = n.size() >= 3 ? n[2] : n.size() == 2 ? (hi - lo) / slices : 1;
  if (step < 1) refuse("its step is " + std::to_string(step) + " (give a step of at least 1 as the fourth value)");
  if (hi < lo) refuse("its last slice comes before its first");
  // The names MetaIO opens: no more than DimSize slices, from MIN by STEP.
  const long long count = std::min(1 + (hi - lo) / step, slices);
  const auto conv = w[0].find('%'), conv_end = w[0].find_first_of("diu", conv);
  const std::string width = w[0].substr(conv + 1, conv_end - conv - 1), head = w[0].substr(0, conv),
                    tail = w[0].substr(conv_end + 1);
  const bool as_unsigned = w[0][conv_end] == 'u';
  const std::string fmt = "%" + width + (as_unsigned ? "llu" : "lld");
  name = [=](long long k) {
    const long long i = lo + k * step;
    char number[32];
    if (as_unsigned) std::snprintf(number, sizeof number, fmt.c_str(), (unsigned long long)(unsigned int)(int)i);
    else std::snprintf(number, sizeof number, fmt.c_str(), i);
    return head + number + tail;
  };
  return count;
}

// MetaImage, read the way MetaIO reads it: a field name runs from the first character that is not
// a space or a line break to the next '=' or ':' (across line breaks), its value to the end of
// the line, and the header ends at ElementDataFile. MetaIO copies names into 255-byte buffers
// with strcpy (found by fuzzing: a name that swallowed the binary data after a broken
// ElementDataFile line), and values into 255-byte buffers too.
DataPlace scan_meta(const fs::path& path) {
  const std::string p = path.string();
  std::ifstream f(path, std::ios::binary);
  std::string data_file = "LOCAL", key, val;
  DataPlace d;
  int line = 1;
  std::size_t column = 0;  // characters of the current line so far
  auto next = [&] {
    const int c = f.get();
    if (c == '\n') ++line, column = 0;
    else if (c != EOF && ++column > kMaxMetaLine)
      throw InvalidData("'" + p + "': header line " + std::to_string(line) + " is longer than " +
                        std::to_string(kMaxMetaLine) + " characters");
    return c;
  };
  bool found = false;
  int ndims = 0;
  std::vector<long long> dims;           // DimSize
  long long slices = 0;                  // the last DimSize value (0: none yet)
  for (int c = next(); c != EOF; c = next()) {
    if (c == ' ' || c == '\r' || c == '\n' || c == '\t') continue;
    key.clear();
    for (; c != EOF && c != '=' && c != ':'; c = next()) {
      if (key.size() >= kMaxMetaLine - 1)
        throw InvalidData("'" + p + "': header line " + std::to_string(line) +
                          ": a field name longer than 254 characters (no '=' after it)");
      key.push_back(char(c));
    }
    if (c == EOF) break;
    val.clear();
    for (c = next(); c != EOF && c != '\n'; c = next()) val.push_back(char(c));
    key.resize(std::min(key.find('\0'), key.size()));  // MetaIO's name is a C string: "ElementDataFile\0" is that
    trim(key), trim(val);                                // field (a slice pattern there went unchecked: SIGFPE, by fuzzing)
    // MetaIO takes a value that starts with T, t or 1 as true.
    if (key == "CompressedData") d.compressed = !val.empty() && (val[0] == 'T' || val[0] == 't' || val[0] == '1');
    if (key == "HeaderSize" && val == "-1") d.header_size = -1;  // -1: data at the end
    if (key == "HeaderSize" && val != "-1") {
      d.skip = byte_count(p, key, val);
      d.header_size = d.skip > (1ull << 31) ? (1ll << 31) : (long long)d.skip;
    }
    if (key == "CompressedDataSize") d.compressed_size = byte_count(p, key, val);
    // MetaIO keeps per-axis fields in arrays of 10 and reads NDims values into each: a larger
    // NDims writes past them, and one of 4e16 spun for ever on a failed stream (found by fuzzing).
    if (key == "NDims") {
      if (!whole_number(val, ndims) || ndims < 1 || ndims > kMaxMetaDims)
        throw InvalidData("'" + p + "': header field 'NDims' is '" + val.substr(0, 40) +
                          "', not a number of dimensions from 1 to " + std::to_string(kMaxMetaDims));
    }
    if (key == "DimSize") {  // MetaIO reads NDims values
      std::istringstream in(val);
      dims.clear();
      for (long long v; int(dims.size()) < std::max(ndims, 1) && in >> v;) dims.push_back(v);
      slices = dims.empty() ? 0 : dims.back();
    }
    if (key == "ElementDataFile") {
      val.resize(std::min(val.find('\0'), val.size()));  // MetaIO's copy is a C string
      if (val.rfind("LIST", 0) != 0 && val.find('%') != std::string::npos) d.pattern_files = check_slice_pattern(p, val, slices, d.slice_name);
      data_file = val;
      found = true;
      break;
    }
  }
  const auto pos = f.tellg();
  d.header_end = found && pos >= 0 ? std::uintmax_t(pos) : file_size_or_zero(path);
  // Slice lists. MetaIO opens each file by its name relative to the header's folder, and leaves
  // the slices of a file it cannot open as zeros (it only prints "cannot open slice"), so each
  // must be there, whole.
  const bool list = data_file.rfind("LIST", 0) == 0;
  if (list || data_file.find('%') != std::string::npos) {
    // Without NDims, or with fewer DimSize values, MetaIO refuses the header or reads a size of 0,
    // which ITK's reader and the dimension check refuse.
    if (ndims < 1 || std::ssize(dims) < ndims) return d;
    long long files = 1;  // LIST [D]: one file per D-dimensional block, D = NDims - 1 by default
    if (list) {
      std::istringstream in(data_file.substr(4));
      double dv = 0;
      int block = in >> dv ? int(dv) : 0;
      if (block <= 0 || block > ndims) block = ndims - 1;
      for (int a = block; a < int(dims.size()); ++a) files = std::min(files * std::max(dims[a], 0ll), kMaxSliceFiles + 1);
      for (std::string name; int(d.slice_names.size()) < files && std::getline(f, name);) {
        while (!name.empty() && (std::isspace(static_cast<unsigned char>(name.back())) ||
                                 !std::isprint(static_cast<unsigned char>(name.back()))))
          name.pop_back();
        d.slice_names.push_back(name);
      }
    } else {
      files = slices;  // a pattern (check_slice_pattern() set its names)
    }
    d.slice_files_needed = files;
    return d;
  }
  d.applies = true;
  if (data_file != "LOCAL") d.data_file = data_file;
  else d.skip = 0;
  return d;
}

// NRRD: every field line bounded (see above).
DataPlace scan_nrrd(const fs::path& path) {
  const std::string p = path.string();
  HeaderLines h(path);
  std::string line, encoding = "raw", data_file;
  bool long_line = false, skip_to_end = false;
  DataPlace d;
  if (!h.next(line, long_line) || line.rfind("NRRD", 0) != 0) return d;  // ITK will say what is wrong
  if (long_line) h.too_long();
  while (h.next(line, long_line)) {
    if (line.empty() && !long_line) break;  // end of the header
    // teem quotes a field line it cannot parse in a fixed-size buffer; key:=value pairs it only
    // stores. A line is a pair the way teem decides it: no known field name before a ": ", so a
    // long line is let through only when its ":=" comes before any ": ".
    const auto field_sep = line.find(": "), pair_sep = line.find(":=");
    const bool pair = pair_sep != std::string::npos && (field_sep == std::string::npos || pair_sep < field_sep);
    if (long_line && (line[0] == '#' || !pair)) h.too_long();
    if (line[0] == '#') continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    std::string key = line.substr(0, colon), val = line.substr(colon + 1);
    if (!val.empty() && val[0] == '=') continue;  // key/value pair
    trim(val);
    if (key == "encoding") encoding = val;
    if (key == "data file" || key == "datafile") data_file = val;
    if (key == "byte skip" || key == "byteskip") {
      if (val == "-1") skip_to_end = true;
      else d.skip = byte_count(p, key, val);
    }
  }
  d.header_end = h.offset();
  if (!data_file.empty()) {
    const fs::path df = data_file_path(path, data_file);
    if (df.string().size() > kMaxNrrdPath)
      throw InvalidData("'" + p + "': the path of its data file is longer than " + std::to_string(kMaxNrrdPath) +
                        " characters");
  }
  // teem only says "Error reading" about a missing detached file: say which file.
  if (!data_file.empty() && data_file.find(' ') == std::string::npos && data_file != "LIST") data_file_size(path, data_file);
  if (encoding != "raw" || skip_to_end) return d;  // compressed or text: teem checks those
  if (data_file.find(' ') != std::string::npos || data_file == "LIST") return d;  // slice lists
  d.data_file = data_file;
  d.applies = true;
  return d;
}

// A MetaImage compressed block in `file` (the header itself when `header_end` is where its
// header ends, else a data or slice file: 0). MetaIO inflates it in a loop that ends only at the
// stream's end or on an error (MET_PerformUncompression), and a zlib header that asks for a
// preset dictionary gets neither: inflate answers Z_NEED_DICT for ever (found by fuzzing, a 13 s
// timeout). MetaIO reads the block from the file's start when CompressedDataSize is 0 or
// missing (it takes the whole file as the block), else from HeaderSize when that is positive,
// else from where its stream stands: after the header, or at a data file's start.
void check_block(const std::string& p, const fs::path& file, std::uintmax_t header_end, const DataPlace& d) {
  const bool sized = d.compressed_size && *d.compressed_size > 0;
  if (sized && d.header_size == -1)
    throw InvalidData("'" + p + "': HeaderSize -1 (raw data at the end of the file) cannot place compressed data");
  const std::uintmax_t start = !sized ? 0 : d.header_size > 0 ? std::uintmax_t(d.header_size) : header_end;
  const std::uintmax_t size = file_size_or_zero(file), have = size - std::min(size, start);
  if (have == 0) truncated(p, 0, 1);
  if (sized && *d.compressed_size > have) truncated(p, have, *d.compressed_size);
  unsigned char b[2] = {0, 0};
  std::ifstream in(file, std::ios::binary);
  in.seekg(std::streamoff(start));
  in.read(reinterpret_cast<char*>(b), 2);
  // zlib's header check (RFC 1950): deflate, a window of at most 32 KiB, FCHECK; FDICT is bit 5.
  const bool zlib = (b[0] & 0x0f) == 8 && (b[0] >> 4) <= 7 && ((b[0] << 8) | b[1]) % 31 == 0;
  if (in.gcount() == 2 && zlib && (b[1] & 0x20))
    throw InvalidData("'" + p + "': its compressed data asks for a preset zlib dictionary, which MetaImage files never carry");
}

// The bytes that are there against the bytes the header promises.
void check_data(const fs::path& path, const DataPlace& d, std::uintmax_t need) {
  const std::string p = path.string();
  if (d.slice_files_needed > 0) {
    const long long named = d.slice_name ? d.pattern_files : std::ssize(d.slice_names);
    if (named < d.slice_files_needed)
      throw InvalidData("'" + p + "': its slice list names " + std::to_string(named) +
                        " files where its DimSize needs " + std::to_string(d.slice_files_needed));
    const std::uintmax_t each = need / std::uintmax_t(d.slice_files_needed);
    for (long long k = 0; k < d.slice_files_needed; ++k) {  // the first missing one ends the walk
      const std::string name = d.slice_name ? d.slice_name(k) : d.slice_names[std::size_t(k)];
      if (name.empty()) throw InvalidData("'" + p + "': its slice list holds an empty file name");
      const std::uintmax_t size = data_file_size(path, name);  // there, and a regular file
      const fs::path file = data_file_path(path, name);
      if (d.compressed) {
        check_block(file.string(), file, 0, d);
      } else {
        const std::uintmax_t have = size - std::min(size, std::uintmax_t(std::max(d.header_size, 0ll)));
        if (have < each) truncated(file.string(), have, each);
      }
    }
    return;
  }
  if (!d.applies) return;
  if (d.compressed) {
    if (d.data_file.empty()) check_block(p, path, d.header_end, d);
    else {
      data_file_size(path, d.data_file);  // there, and a regular file
      const fs::path df = data_file_path(path, d.data_file);
      check_block(df.string(), df, 0, d);
    }
    return;
  }
  std::uintmax_t have = d.data_file.empty() ? file_size_or_zero(path) - std::min(file_size_or_zero(path), d.header_end)
                                            : data_file_size(path, d.data_file);
  have -= std::min(have, d.skip);
  if (have < need) truncated(p, have, need);
}

// Decompresses a gzip file to count its bytes, never to keep them, and returns how many it holds
// (zlib's gzread ignores what follows the last member, so a damaged or appended-to file read as
// whole). Members may follow one another (gzip's concatenation); anything else after the last is
// InvalidData, as is a corrupt or truncated stream. Stops counting at `enough` bytes past the
// header unless trailing bytes are still to be checked: a gzip bomb costs time bounded by its
// claim.
std::uintmax_t gzip_scan(const fs::path& path, std::uintmax_t enough) {
  const std::string p = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot open '" + p + "'");
  static thread_local std::vector<unsigned char> ibuf(1 << 16), obuf(1 << 20);
  z_stream z{};
  if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK) throw IoError("'" + p + "': zlib could not start");
  std::uintmax_t out = 0;
  bool member_done = false, any = false, plenty = false;
  auto fail = [&](const std::string& why) {
    inflateEnd(&z);
    throw InvalidData("'" + p + "': " + why);
  };
  for (;;) {
    if (z.avail_in == 0) {
      in.read(reinterpret_cast<char*>(ibuf.data()), std::streamsize(ibuf.size()));
      z.next_in = ibuf.data();
      z.avail_in = unsigned(in.gcount());
      if (z.avail_in == 0) break;  // end of file
    }
    if (member_done) {
      // What follows a finished member must be another member.
      if (z.next_in[0] != 0x1f || (z.avail_in > 1 && z.next_in[1] != 0x8b))
        fail("bytes follow the end of the compressed data (a damaged file, or something appended to it)");
      inflateReset(&z);
      member_done = false;
    }
    z.next_out = obuf.data();
    z.avail_out = unsigned(obuf.size());
    const int r = inflate(&z, Z_NO_FLUSH);
    out += obuf.size() - z.avail_out;
    any = true;
    if (r == Z_STREAM_END) {
      member_done = true;
      continue;
    }
    if (r != Z_OK && r != Z_BUF_ERROR) fail("compressed data is corrupt or truncated");
    if (out > enough + (std::uintmax_t(1) << 30)) {  // far past what the header claims: enough said
      plenty = true;
      break;
    }
  }
  inflateEnd(&z);
  if (!any || (!member_done && !plenty)) throw InvalidData("'" + p + "': compressed data is corrupt or truncated");
  return out;
}

// sizeof_hdr of a (possibly gzipped, possibly byte-swapped) NIfTI file: 348, 540, or 0.
std::uint32_t nifti_header_size(const fs::path& path) {
  gzFile g = gzopen(path.string().c_str(), "rb");
  if (!g) return 0;
  unsigned char b[4];
  const int got = gzread(g, b, 4);
  gzclose(g);
  if (got != 4) return 0;
  const std::uint32_t le = b[0] | (b[1] << 8) | (b[2] << 16) | (std::uint32_t(b[3]) << 24);
  const std::uint32_t be = b[3] | (b[2] << 8) | (b[1] << 16) | (std::uint32_t(b[0]) << 24);
  return le == 348 || le == 540 ? le : be == 348 || be == 540 ? be : 0;
}

// NIfTI-1 numbers ITK feeds to an SVD that aborts the process on a non-finite value: pixdim,
// the quaternion and its offsets, the sform rows. Checked before ITK reads the header.
void check_nifti_numbers(const fs::path& path) {
  gzFile g = gzopen(path.string().c_str(), "rb");
  if (!g) return;
  unsigned char h[348];
  const int got = gzread(g, h, 348);
  gzclose(g);
  if (got != 348) return;  // ITK says what is wrong
  // Byte order as the NIfTI library decides it: dim[0] must be 1..7 (sizeof_hdr may be wrong).
  std::int16_t dim0;
  std::memcpy(&dim0, h + 40, 2);
  const bool swap = dim0 < 1 || dim0 > 7;
  auto f32 = [&](int at) {
    unsigned char b[4];
    for (int i = 0; i < 4; ++i) b[i] = h[at + (swap ? 3 - i : i)];
    float v;
    std::memcpy(&v, b, 4);
    return v;
  };
  const std::pair<int, int> ranges[] = {{76, 108}, {132, 136}, {256, 328}};  // pixdim, slice info, q/sform
  for (const auto& [lo, hi] : ranges)
    for (int at = lo; at < hi; at += 4) {
      const float v = f32(at);
      if (!std::isfinite(v) || std::abs(v) > 1e15f)
        throw InvalidData("'" + path.string() + "': the NIfTI header holds a number that is not finite (byte " +
                          std::to_string(at) + ")");
    }
}

// Whether a gzip file decompresses to its end without an error (read in 1 MiB blocks, kept nowhere).
bool gzip_intact(const fs::path& path) {
  gzFile g = gzopen(path.string().c_str(), "rb");
  if (!g) return false;
  std::vector<char> buf(1 << 20);
  int n;
  while ((n = gzread(g, buf.data(), unsigned(buf.size()))) > 0) {
  }
  int err = 0;
  gzerror(g, &err);
  gzclose(g);
  return n == 0 && (err == Z_OK || err == Z_STREAM_END);
}

// NIfTI-1 (348-byte header, vox_offset a float at 108) and NIfTI-2 (540 bytes, an int64 at
// 168), either byte order, plain or gzipped.
void check_nifti(const fs::path& path, bool gz, std::uintmax_t need) {
  const std::string p = path.string();
  gzFile g = gzopen(p.c_str(), "rb");
  if (!g) throw IoError("'" + p + "': cannot open for reading");
  unsigned char hdr[540];
  const int got = gzread(g, hdr, 348);
  if (got != 348) {
    gzclose(g);
    throw InvalidData("'" + p + "': NIfTI header truncated");
  }
  auto swapped = [](const unsigned char* b, std::size_t n, bool swap) {
    unsigned char t[8];
    for (std::size_t i = 0; i < n; ++i) t[i] = swap ? b[n - 1 - i] : b[i];
    std::uint64_t v = 0;
    std::memcpy(&v, t, n);
    return v;
  };
  const std::uint32_t s_native = std::uint32_t(swapped(hdr, 4, false)), s_swapped = std::uint32_t(swapped(hdr, 4, true));
  const bool swap = s_native != 348 && s_native != 540;
  const std::uint32_t sizeof_hdr = swap ? s_swapped : s_native;
  std::uintmax_t header = 348, offset = 352;
  if (sizeof_hdr == 540) {
    if (gzread(g, hdr + 348, 540 - 348) != 540 - 348) {
      gzclose(g);
      throw InvalidData("'" + p + "': NIfTI-2 header truncated");
    }
    header = 540;
    const std::int64_t vo = std::int64_t(swapped(hdr + 168, 8, swap));
    offset = vo >= 540 ? std::uintmax_t(vo) : 544;
  } else if (sizeof_hdr == 348) {
    const std::uint32_t bits = std::uint32_t(swapped(hdr + 108, 4, swap));
    float vo;
    std::memcpy(&vo, &bits, 4);
    offset = (std::isfinite(vo) && vo >= 348 && vo < 1e15f) ? std::uintmax_t(vo) : 352;
  } else {
    gzclose(g);
    return;  // not NIfTI at all: ITK says so
  }
  std::uintmax_t have = header;
  if (gz) {
    gzclose(g);
    have = gzip_scan(path, offset + need);
  } else {
    gzclose(g);
    have = file_size_or_zero(path);
  }
  if (have < offset + need) truncated(p, have, offset + need);
}

// teem refuses a zero or negative spacing with "Error reading": say which field is wrong.
void nrrd_spacing_reason(const fs::path& path) {
  HeaderLines h(path);
  std::string line;
  bool long_line = false;
  while (h.next(line, long_line) && h.number() < 256 && !line.empty()) {
    // teem also fails on a non-finite origin or direction with nothing but "Error reading".
    for (const char* field : {"space origin:", "space directions:"}) {
      if (line.rfind(field, 0) != 0) continue;
      std::string v = line.substr(std::strlen(field));
      for (char& c : v) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (v.find("nan") != std::string::npos || v.find("inf") != std::string::npos)
        throw InvalidData("'" + path.string() + "': its " + std::string(field, std::strlen(field) - 1) +
                          " holds a value that is not a finite number (" + line.substr(std::strlen(field)).substr(0, 60) + ")");
    }
    if (line.rfind("spacings:", 0) != 0) continue;
    std::istringstream is(line.substr(9));
    std::string tok;
    while (is >> tok) {
      char* end = nullptr;
      const double v = std::strtod(tok.c_str(), &end);
      if (tok != "nan" && tok != "NaN" && (!std::isfinite(v) || v <= 0))
        throw InvalidData("'" + path.string() + "': spacing " + tok + " is not a positive, finite length");
    }
  }
}

}  // namespace

AnyGrid read_itk(const fs::path& path, VolumeFormat f) {
  const std::string p = path.string();
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError("'" + p + "': cannot open for reading");
  }
  const bool nrrd = f == VolumeFormat::nrrd || f == VolumeFormat::nhdr, meta = f == VolumeFormat::mha || f == VolumeFormat::mhd;
  const DataPlace place = nrrd ? scan_nrrd(path) : meta ? scan_meta(path) : DataPlace{};
  if (f == VolumeFormat::nifti || f == VolumeFormat::nifti_gz) check_nifti_numbers(path);
  auto io = make_io(f);
  try {
    const QuietStderr quiet;
    if (!io->CanReadFile(p.c_str())) {
      if ((f == VolumeFormat::nifti || f == VolumeFormat::nifti_gz) && nifti_header_size(path) == 540)
        throw InvalidData("'" + p + "': a NIfTI-2 file, which this build's ITK cannot read (save it as NIfTI-1 or NRRD)");
      if (f == VolumeFormat::nifti_gz && !gzip_intact(path))
        throw InvalidData("'" + p + "': compressed data is corrupt or truncated");
      throw InvalidData("'" + p + "': not a valid " + std::string(to_string(f)) + " file");
    }
    io->SetFileName(p);
    io->ReadImageInformation();
  } catch (const itk::ExceptionObject& e) {
    if (nrrd) nrrd_spacing_reason(path);
    throw InvalidData("'" + p + "': unreadable header: " + itk_one_line(e.GetDescription()));
  }
  const unsigned nd = io->GetNumberOfDimensions();
  if (nd < 2) throw InvalidData("'" + p + "': needs 2 or 3 dimensions, has " + std::to_string(nd));
  for (unsigned a = 3; a < nd; ++a)
    if (io->GetDimensions(a) != 1)
      throw InvalidData("'" + p + "': has " + std::to_string(nd) +
                        " dimensions; only 3-D scalar volumes are supported");
  if (io->GetNumberOfComponents() != 1)
    throw InvalidData("'" + p + "': has " + std::to_string(io->GetNumberOfComponents()) +
                      " components per voxel; only scalar volumes are supported");
  VoxelType t;
  try {  // GetComponentSize() throws for a type the header names but ITK does not know
    t = itk_voxel_type(io->GetComponentType(), io->GetComponentSize(), p);
  } catch (const itk::ExceptionObject& e) {
    throw InvalidData("'" + p + "': unreadable header: " + itk_one_line(e.GetDescription()));
  }
  Geometry g;
  for (unsigned a = 0; a < 3; ++a) {
    if (a < nd) {
      const auto n = io->GetDimensions(a);
      if (n == 0 || n > 1000000) throw InvalidData("'" + p + "': bad dimension " + std::to_string(n));
      g.dims[a] = int(n);
      g.spacing[a] = io->GetSpacing(a);
      g.origin[a] = io->GetOrigin(a);
      const auto dir = io->GetDirection(a);  // axis a in world coordinates
      for (unsigned r = 0; r < 3; ++r) g.direction[3 * r + a] = r < dir.size() ? dir[r] : (r == a);
    } else {
      g.dims[a] = 1;
      for (unsigned r = 0; r < 3; ++r) g.direction[3 * r + a] = (r == a);
    }
  }
  try {
    g.validate();
  } catch (const InvalidData& e) {
    throw InvalidData("'" + p + "': " + e.what());
  }
  const std::uintmax_t need = std::uintmax_t(g.voxel_count()) * voxel_size(t);
  // The budget first: a header that claims more than this machine allows is refused before its
  // data is measured (or, gzipped, decompressed to count).
  check_memory(need, "'" + p + "': a " + std::to_string(g.dims[0]) + "x" + std::to_string(g.dims[1]) + "x" +
                         std::to_string(g.dims[2]) + " " + std::string(to_string(t)) + " volume");
  check_data(path, place, need);
  if (f == VolumeFormat::nifti || f == VolumeFormat::nifti_gz) check_nifti(path, f == VolumeFormat::nifti_gz, need);
  AnyGrid out = make_grid(t, g);
  itk_read_all(io, data_of(out), p, "pixel data truncated or unreadable");
  return out;
}

void write_itk(const fs::path& staged, const AnyGrid& v, VolumeFormat f, bool compress) {
  const std::string p = staged.string();
  const Geometry& g = geometry_of(v);
  auto io = make_io(f);
  io->SetNumberOfDimensions(3);
  itk::ImageIORegion region(3);
  for (unsigned a = 0; a < 3; ++a) {
    io->SetDimensions(a, unsigned(g.dims[a]));
    io->SetSpacing(a, g.spacing[a]);
    io->SetOrigin(a, g.origin[a]);
    std::vector<double> dir{g.direction[a], g.direction[3 + a], g.direction[6 + a]};
    io->SetDirection(a, dir);
    region.SetIndex(a, 0);
    region.SetSize(a, std::size_t(g.dims[a]));
  }
  io->SetIORegion(region);
  io->SetPixelType(itk::IOPixelEnum::SCALAR);
  io->SetComponentType(to_itk(type_of(v)));
  io->SetNumberOfComponents(1);
  io->SetUseCompression(compress || f == VolumeFormat::nifti_gz);
  io->SetFileName(p);
  try {
    io->WriteImageInformation();
    io->Write(data_of(v));
  } catch (const itk::ExceptionObject& e) {
    throw IoError("cannot write '" + staged.filename().string() + "': " + itk_one_line(e.GetDescription()));
  }
}

}  // namespace voxrig::backend

// The backend's entry (core/plugin.hpp): the table io/itk_io.cpp forwards to.
extern "C" const void* voxrig_itk_io() {
  static const voxrig::detail::ItkTable table{&voxrig::backend::read_itk, &voxrig::backend::write_itk};
  return &table;
}
