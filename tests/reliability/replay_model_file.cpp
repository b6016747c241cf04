// The fuzz/fuzz_model_file.cpp harness compiled into the test suite with a renamed
// entry point, so the committed corpus is replayed by every compiler and
// sanitizer build (test_fuzz_replay.cpp), not only by the clang fuzz build.
#define LLVMFuzzerTestOneInput bipose_replay_model_file
#include "../../fuzz/fuzz_model_file.cpp"
