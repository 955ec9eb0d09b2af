// Built only with -DVOXRIG_FUZZ=ON, where the code that reads files is compiled with
// -fsanitize-coverage=trace-cmp so that one build serves the sanitizer tests and the fuzzers.
// The comparison callbacks must exist in every program: these do nothing, and libFuzzer's strong
// definitions replace them in the fuzz harnesses (which feed them to its value profile). The two
// floating-point ones GCC also emits have no libFuzzer counterpart.
#include <cstdint>

#define VOXRIG_WEAK extern "C" __attribute__((weak, visibility("default")))
VOXRIG_WEAK void __sanitizer_cov_trace_cmp1(std::uint8_t, std::uint8_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_cmp2(std::uint16_t, std::uint16_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_cmp4(std::uint32_t, std::uint32_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_cmp8(std::uint64_t, std::uint64_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_const_cmp1(std::uint8_t, std::uint8_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_const_cmp2(std::uint16_t, std::uint16_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_const_cmp4(std::uint32_t, std::uint32_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_const_cmp8(std::uint64_t, std::uint64_t) {}
VOXRIG_WEAK void __sanitizer_cov_trace_switch(std::uint64_t, std::uint64_t*) {}
VOXRIG_WEAK void __sanitizer_cov_trace_cmpf(float, float) {}
VOXRIG_WEAK void __sanitizer_cov_trace_cmpd(double, double) {}
