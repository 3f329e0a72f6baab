#pragma once
// The fuzz targets' assertion: always on (assert() vanishes under NDEBUG) and fatal, so that
// libFuzzer keeps the input that broke a property as a crash, like any sanitizer report.

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(condition)                                                                 \
  do {                                                                                        \
    if (!(condition)) {                                                                       \
      std::fprintf(stderr, "%s:%d: FUZZ_CHECK failed: %s\n", __FILE__, __LINE__, #condition); \
      std::abort();                                                                           \
    }                                                                                         \
  } while (false)
