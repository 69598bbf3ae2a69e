# The small pure helpers of components/common.
magpie_add_gtest(magpie_test_common SOURCES latest_by_key_test.cpp cli_test.cpp LIBS magpie_common)
