// NACRE_SANITIZED is defined when the test is built with AddressSanitizer (clang or g++): for tests that
// must do less, or other, under the sanitizer build (scripts/test's second pass).
#pragma once

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define NACRE_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) && !defined(NACRE_SANITIZED)
#define NACRE_SANITIZED 1
#endif
