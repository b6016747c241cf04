// The fuzz/fuzz_cli_files.cpp harness compiled into the test suite with a renamed
// entry point, so its committed corpus is replayed by every compiler and
// sanitizer build (test_fuzz_replay.cpp), not only by the clang fuzz build.
#define LLVMFuzzerTestOneInput bipose_replay_cli_files
#include "../../fuzz/fuzz_cli_files.cpp"
