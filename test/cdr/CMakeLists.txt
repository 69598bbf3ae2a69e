# The CDR printer (the spy's echo): samples serialized by our generated types printed from their
# ros2idl schema texts alone, field selection, truncated and garbage samples, schema parse errors.
magpie_add_gtest(magpie_test_cdr_printer
  SOURCES cdr_printer_test.cpp
  LIBS magpie_cdr magpie_msgs magpie_schemas
  TIMEOUT 60)

# The receivers' sample checks: bounds, keys, booleans, enums, finite floats, cut samples, and
# every type of idl/ passing when our generated code serialised it.
magpie_add_gtest(magpie_test_cdr_check
  SOURCES sample_check_test.cpp
  LIBS magpie_cdr magpie_msgs magpie_schemas
  TIMEOUT 60)

# The receive-side guard's cost, side by side with the generated type alone.
magpie_add_benchmark(magpie_bench_sample_check SOURCES bench_sample_check.cpp LIBS magpie_runtime magpie_msgs)
