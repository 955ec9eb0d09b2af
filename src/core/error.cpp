#include "voxrig/core/error.hpp"
// The error types are header-only; this unit anchors their vtables in the library.
namespace voxrig {}
