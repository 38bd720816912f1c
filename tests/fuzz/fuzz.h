/* The libFuzzer entry point every harness in tests/fuzz/ defines (docs/fuzzing.md). A harness
 * feeds the bytes to one reader, uses what it returns, frees everything and never prints; a
 * broken invariant is abort(), so libFuzzer and the replay driver (replay.c) both catch it. */
#ifndef SDC_FUZZ_H
#define SDC_FUZZ_H

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
