// GCC's -fsanitize-coverage=trace-cmp also traces floating-point comparisons, through two
// callbacks libFuzzer's engine does not define (clang never emits them). They carry no coverage
// libFuzzer could use, so they do nothing.
extern "C" {
void __sanitizer_cov_trace_cmpf(float, float) {}
void __sanitizer_cov_trace_cmpd(double, double) {}
}
