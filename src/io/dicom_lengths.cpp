#include "dicom_lengths.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <system_error>

#include "voxrig/core/error.hpp"

namespace fs = std::filesystem;

namespace voxrig::detail {

namespace {

unsigned u16le(const unsigned char* b) { return unsigned(b[0] | (b[1] << 8)); }

// A value representation DICOM defines (GDCM's VR::IsValid): two capital letters alone are not
// one (found by fuzzing: a meta group whose first VR was "UB", which GDCM then read as implicit
// and asserted on).
bool has_vr(const unsigned char* b) {
  static const char* const vrs[] = {"AE", "AS", "AT", "CS", "DA", "DS", "DT", "FD", "FL", "IS", "LO",
                                    "LT", "OB", "OD", "OF", "OL", "OV", "OW", "PN", "SH", "SL", "SQ",
                                    "SS", "ST", "SV", "TM", "UC", "UI", "UL", "UN", "UR", "US", "UT", "UV"};
  for (const char* v : vrs)
    if (b[0] == static_cast<unsigned char>(v[0]) && b[1] == static_cast<unsigned char>(v[1])) return true;
  return false;
}

// GDCM guesses a syntax from the first element with VR::GetVRType, which also takes "??" (its
// name for an invalid VR) as a VR: explicit, then refused by the walk (found by fuzzing).
bool guess_vr(const unsigned char* b) { return has_vr(b) || (b[0] == '?' && b[1] == '?'); }

std::string tag(unsigned group, unsigned element) {
  char t[16];
  std::snprintf(t, sizeof t, "%04x,%04x", group, element);
  return std::string(t);
}

// GDCM reads the image attributes through typed accessors that assert the element's VR is the
// dictionary's (found by fuzzing: Rows stored as UI). Those it reads for a slice, checked here.
void check_typed_vr(const fs::path& path, unsigned group, unsigned element, const char* vr) {
  struct Typed {
    unsigned group, element;
    const char* vr;
    const char* name;
  };
  static const Typed typed[] = {
      {0x0018, 0x0050, "DS", "Slice Thickness"},       {0x0018, 0x0088, "DS", "Spacing Between Slices"},
      {0x0020, 0x0013, "IS", "Instance Number"},       {0x0020, 0x0032, "DS", "Image Position (Patient)"},
      {0x0020, 0x0037, "DS", "Image Orientation (Patient)"}, {0x0028, 0x0002, "US", "Samples per Pixel"},
      {0x0028, 0x0004, "CS", "Photometric Interpretation"}, {0x0028, 0x0006, "US", "Planar Configuration"},
      {0x0028, 0x0008, "IS", "Number of Frames"},      {0x0028, 0x0010, "US", "Rows"},
      {0x0028, 0x0011, "US", "Columns"},               {0x0028, 0x0030, "DS", "Pixel Spacing"},
      {0x0028, 0x0034, "IS", "Pixel Aspect Ratio"},    {0x0028, 0x0100, "US", "Bits Allocated"},
      {0x0028, 0x0101, "US", "Bits Stored"},           {0x0028, 0x0102, "US", "High Bit"},
      {0x0028, 0x0103, "US", "Pixel Representation"},  {0x0028, 0x1050, "DS", "Window Center"},
      {0x0028, 0x1051, "DS", "Window Width"},          {0x0028, 0x1052, "DS", "Rescale Intercept"},
      {0x0028, 0x1053, "DS", "Rescale Slope"},         {0x0028, 0x1054, "LO", "Rescale Type"},
      {0x0054, 0x0081, "US", "Number of Slices"},
  };
  for (const Typed& t : typed)
    if (group == t.group && element == t.element && std::strcmp(vr, t.vr) != 0)
      throw InvalidData("'" + path.string() + "': corrupt DICOM: " + t.name + " (" + tag(group, element) +
                        ") is stored as " + vr + " where DICOM says " + t.vr);
}

// The walk over a file's elements: where it is, the syntax it reads them in, and what it has
// seen that later elements are checked against.
class ElementWalk {
 public:
  ElementWalk(const fs::path& path, std::uint64_t size) : path_(path), f_(path, std::ios::binary), size_(size) {}

  // Finds the file meta group or guesses the data set's syntax the way GDCM does. False for a
  // file that is not DICOM (GDCM gives up on it cleanly).
  bool start();
  // Walks every element; throws InvalidData at the first that GDCM would mishandle.
  void run();

 private:
  unsigned u16(const unsigned char* b) const { return big_ ? unsigned((b[0] << 8) | b[1]) : u16le(b); }
  std::uint32_t u32(const unsigned char* b) const {
    return big_ ? (std::uint32_t(b[0]) << 24) | (std::uint32_t(b[1]) << 16) | (std::uint32_t(b[2]) << 8) | std::uint32_t(b[3])
                : std::uint32_t(b[0]) | (std::uint32_t(b[1]) << 8) | (std::uint32_t(b[2]) << 16) | (std::uint32_t(b[3]) << 24);
  }
  [[noreturn]] void fail(const std::string& what) const { throw InvalidData("'" + path_.string() + "': " + what); }
  // The syntax of a data set without a meta group, from its first element `e` (20 bytes).
  bool guess_syntax(const unsigned char* e);
  // Where the meta group ends, the transfer syntax it named applies. False: not walked further.
  bool end_of_meta(const unsigned char* h, bool& reread);
  // The length and header size of an explicit-VR element whose first 8 bytes are h. False: stop.
  bool explicit_length(unsigned char* h, unsigned group, unsigned element, std::uint64_t& len, std::uint64_t& header);
  // The pixel format elements GDCM asserts on (US values).
  void check_pixel_format(unsigned group, unsigned element, std::uint64_t len, std::uint64_t header);

  const fs::path& path_;
  std::ifstream f_;
  const std::uint64_t size_;
  bool big_ = false;  // the data set's byte order (a file meta group is always little endian)
  std::uint64_t at_ = 0;
  bool implicit_ = false, meta_ = true;
  std::string syntax_;
  bool fragments_ = false;  // inside encapsulated pixel data: items of bytes, then a delimiter
  int bits_allocated_ = -1;  // the last Bits Allocated seen, -1 before one
};

bool ElementWalk::start() {
  unsigned char head[132] = {};
  f_.read(reinterpret_cast<char*>(head), 132);  // a file shorter than the preamble can still start a meta group
  f_.clear();
  // A file meta group starts after the 128-byte preamble and "DICM", or, in files written
  // without the preamble, at byte 0. Either way it is explicit VR little endian by the
  // standard; GDCM asserts (abort()) on a preamble-less meta group it has to read as implicit
  // (found by fuzzing).
  if (size_ >= 132 && std::memcmp(head + 128, "DICM", 4) == 0) at_ = 132;
  // After "DICM" the file is DICOM to GDCM, whatever follows: too few bytes for an element
  // header are a cut file, not something GDCM passes over (it asserted, found by fuzzing).
  if (at_ == 132 && size_ - at_ < 8)
    fail("truncated DICOM: " + std::to_string(size_ - at_) + " bytes after the DICM marker, too few for an element header");
  unsigned char e[20] = {};  // the first element (and the start of the second)
  f_.seekg(std::streamoff(at_));
  f_.read(reinterpret_cast<char*>(e), sizeof e);
  f_.clear();
  if (u16le(e) == 0x0002) return true;
  // No meta group, after a preamble or without one: the data set's syntax, guessed the way GDCM
  // guesses it (FileMetaInformation::ReadCompat), so that the walk reads what GDCM will read.
  // GDCM asserted on, or allocated for, such files that it guessed as explicit big endian (found
  // by fuzzing).
  meta_ = false;
  return guess_syntax(e);
}

bool ElementWalk::guess_syntax(const unsigned char* e) {
  const unsigned group = u16le(e), element = u16le(e + 2);
  if (group == 0x0008) {  // identifying group first: little endian
    implicit_ = !guess_vr(e + 4);
  } else if (group == 0x0800) {  // ACR-NEMA big endian
    big_ = true, implicit_ = !guess_vr(e + 4);
  } else if (element == 0x0010) {  // a private creator
    implicit_ = true;
  } else if (guess_vr(e + 4)) {
    big_ = group > 0xff || element > 0xff;
  } else if (group == 0 && element == 0 && u32(e + 4) == 4) {
    // GDCM reads past a (0000,0000) element, guesses again from the next one and asserts that
    // this guess is implicit little endian.
    implicit_ = true;
    const unsigned g2 = u16le(e + 12), e2 = u16le(e + 14);
    const bool implicit_le = at_ + 20 <= size_ && ((g2 == 0x0008 && !guess_vr(e + 16)) ||
                                                   (g2 != 0x0002 && g2 != 0x0008 && g2 != 0x0800 && e2 == 0x0010));
    if (!implicit_le) fail("corrupt DICOM: a (0000,0000) element not followed by an implicit one");
  } else {
    return false;  // not DICOM (a TIFF slice, a text file)
  }
  return true;
}

bool ElementWalk::end_of_meta(const unsigned char* h, bool& reread) {
  meta_ = false;
  while (!syntax_.empty() && (syntax_.back() == '\0' || syntax_.back() == ' ')) syntax_.pop_back();
  if (syntax_ == "1.2.840.10008.1.2.1.99") return false;  // deflated: not walked
  // Without a transfer syntax (an empty meta group, or none) GDCM reads the data set as
  // explicit VR when its first element has a VR, else implicit.
  implicit_ = syntax_.empty() ? !guess_vr(h + 4) : syntax_ == "1.2.840.10008.1.2";
  if (syntax_ == "1.2.840.10008.1.2.2") {  // explicit big endian: the tag was read in the meta's order
    big_ = true;
    reread = true;
  }
  return true;
}

bool ElementWalk::explicit_length(unsigned char* h, unsigned group, unsigned element, std::uint64_t& len,
                                  std::uint64_t& header) {
  const char vr[3] = {char(h[4]), char(h[5]), 0};
  // GDCM asserts (abort()) on a VR it does not know (found by fuzzing).
  if (!has_vr(h + 4)) fail("corrupt DICOM: element (" + tag(group, element) + ") has no valid value representation");
  // The file meta group holds no sequences; GDCM asserts on one there (found by fuzzing).
  if (meta_ && group == 2 && std::strcmp(vr, "SQ") == 0)
    fail("corrupt DICOM: a sequence (" + tag(group, element) + ") in the file meta group");
  check_typed_vr(path_, group, element, vr);
  static const char* long_vrs[] = {"OB", "OD", "OF", "OL", "OV", "OW", "SQ", "SV", "UC", "UN", "UR", "UT", "UV"};
  bool long_form = false;
  for (const char* v : long_vrs) long_form |= std::strcmp(vr, v) == 0;
  if (long_form) {
    // A long-form header cut by the end of the file: GDCM asserts on it as on a cut short one.
    if (at_ + 12 > size_ || !f_.read(reinterpret_cast<char*>(h + 8), 4))
      fail("truncated DICOM: the header of element (" + tag(group, element) + ") runs past the end of the file");
    len = u32(h + 8), header = 12;
    // Encapsulated pixel data holds fragments, not elements: walked as such.
    if (group == 0x7FE0 && element == 0x0010 && len == 0xFFFFFFFFu) fragments_ = true, len = 0;
    if (std::strcmp(vr, "SQ") == 0 || len == 0xFFFFFFFFu) len = 0;  // walk into sequences
  } else {
    len = u16(h + 6), header = 8;
  }
  // The transfer syntax, when the file holds it whole (a cut one is refused by the length check:
  // GDCM asserted on a meta group that ended inside it, found by fuzzing).
  if (meta_ && group == 2 && element == 0x10 && len < 256 && at_ + header + len <= size_) {
    syntax_.resize(len);
    if (!f_.read(syntax_.data(), std::streamsize(len))) return false;
  }
  return true;
}

void ElementWalk::check_pixel_format(unsigned group, unsigned element, std::uint64_t len, std::uint64_t header) {
  // The pixel format, read as GDCM reads it (US values), on which GDCM asserts otherwise (all
  // found by fuzzing): Samples per Pixel 1, 3 or 4 (all DICOM allows), Bits Stored <= Bits
  // Allocated (also: no pixel data without Bits Allocated), Pixel Representation 0 or 1.
  if (group == 0x0028 && (element == 0x0002 || element == 0x0100 || element == 0x0101 || element == 0x0103) &&
      len >= 2 && at_ + header + 2 <= size_) {
    unsigned char v[2];
    f_.seekg(std::streamoff(at_ + header));
    if (f_.read(reinterpret_cast<char*>(v), 2)) {
      const unsigned value = u16(v);
      if (element == 0x0002 && value != 1 && value != 3 && value != 4)
        fail("corrupt DICOM: Samples per Pixel (0028,0002) is " + std::to_string(value) + "; DICOM allows 1, 3 or 4");
      if (element == 0x0100) bits_allocated_ = int(value);
      if (element == 0x0101 && bits_allocated_ >= 0 && int(value) > bits_allocated_)
        fail("corrupt DICOM: Bits Stored (0028,0101) is " + std::to_string(value) + ", more than Bits Allocated (" +
             std::to_string(bits_allocated_) + ")");
      if (element == 0x0103 && value > 1)
        fail("corrupt DICOM: Pixel Representation (0028,0103) is " + std::to_string(value) +
             "; DICOM allows 0 (unsigned) or 1 (signed)");
    }
  }
  if (group == 0x7FE0 && element == 0x0010 && !meta_ && bits_allocated_ < 0)
    fail("corrupt DICOM: pixel data without Bits Allocated (0028,0100)");
}

void ElementWalk::run() {
  while (at_ + 8 <= size_) {
    unsigned char h[12];
    f_.seekg(std::streamoff(at_));
    if (!f_.read(reinterpret_cast<char*>(h), 8)) return;
    const unsigned group = u16(h), element = u16(h + 2);
    if (meta_ && group != 2) {  // the meta group ended: the data set's syntax applies
      bool reread = false;
      if (!end_of_meta(h, reread)) return;
      if (reread) continue;
    }
    std::uint64_t len, header;
    if (fragments_) {
      // Encapsulated pixel data: fragments (items of bytes) up to a sequence delimiter. GDCM
      // asserted on anything else there (found by fuzzing).
      if (group != 0xFFFE || (element != 0xE000 && element != 0xE0DD))
        fail("corrupt DICOM: element (" + tag(group, element) + ") inside encapsulated pixel data, where only fragments belong");
      len = u32(h + 4), header = 8;
      if (len == 0xFFFFFFFFu) fail("corrupt DICOM: a pixel-data fragment of undefined length");
      if (element == 0xE0DD) fragments_ = false;
    } else if (group == 0xFFFE) {  // item and delimiters: tag + 4-byte length, no VR
      len = u32(h + 4), header = 8;
      if (element == 0xE000) len = 0;  // walk into the item
    } else if (implicit_) {
      len = u32(h + 4), header = 8;
      if (group == 0x7FE0 && element == 0x0010 && len == 0xFFFFFFFFu) fragments_ = true, len = 0;
    } else if (!explicit_length(h, group, element, len, header)) {
      return;
    }
    if (len == 0xFFFFFFFFu) len = 0;
    check_pixel_format(group, element, len, header);
    if (at_ + header + len > size_)
      fail("truncated or corrupt DICOM: element (" + tag(group, element) + ") claims " + std::to_string(len) +
           " bytes, more than the file holds");
    at_ += header + len;
  }
  // A file that ends with its meta group: GDCM asserts reading past it (found by fuzzing).
  if (meta_ && at_ == size_) fail("truncated DICOM: the file ends after its file meta group, with no data set");
  // A piece of an element header at the end: GDCM asserts on the VR it cannot read (found by
  // fuzzing).
  if (at_ < size_)
    fail("truncated DICOM: " + std::to_string(size_ - at_) + " bytes after the last element, too few for an element header");
}

}  // namespace

void check_dicom_lengths(const fs::path& path) {
  std::error_code ec;
  const std::uint64_t size = fs::file_size(path, ec);
  if (ec || size == 0) return;
  // No element header fits in 1 to 7 bytes; GDCM asserts on such a file, with a meta group or
  // without (found by fuzzing).
  if (size < 8)
    throw InvalidData("'" + path.string() + "': " + std::to_string(size) +
                      " bytes, too few for an element header: not a slice (remove it from the folder)");
  ElementWalk walk(path, size);
  if (walk.start()) walk.run();
}

}  // namespace voxrig::detail
