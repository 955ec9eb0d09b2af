#pragma once
// The walk of a DICOM Part-10 file's data elements made before GDCM reads it (private to src/io).
#include <filesystem>

namespace voxrig::detail {

// GDCM allocates (and zeroes) whatever length a data element claims before it reads the bytes,
// so a corrupt file claiming a 4 GB element takes seconds and gigabytes (found by fuzzing).
// Before GDCM sees a Part-10 file ("DICM" after the preamble), walk its elements and refuse one
// whose defined length runs past the end of the file (InvalidData naming the file). Sequences and
// items are walked into, undefined lengths (0xFFFFFFFF) are left to GDCM; big-endian and deflated
// syntaxes are not walked. Files without the Part-10 preamble are left to GDCM.
void check_dicom_lengths(const std::filesystem::path& path);

}  // namespace voxrig::detail
