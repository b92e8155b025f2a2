# A test that fails with MESSAGE (cmake -DMESSAGE=... -P fail.cmake): stands in for a
# suite that could not be built (tests/CMakeLists.txt).
message(FATAL_ERROR "${MESSAGE}")
