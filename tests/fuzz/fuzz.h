/* The fuzz targets: each file fuzz_<name>.c defines LLVMFuzzerTestOneInput for one parser of outside
 * input. `make fuzz` links them with libFuzzer (clang, ASan/UBSan, tests/fuzz/run.sh); the normal build
 * links them with replay_main.c, which runs them over files, so the seed corpora and every crash kept
 * in tests/fuzz/regressions/<name>/ run in `make test` (test_fuzz_regressions). */
#ifndef AHRSLAB_FUZZ_H
#define AHRSLAB_FUZZ_H

#include <stddef.h>
#include <stdint.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#endif
