// Decodes serialized samples of any magpie type into YAML-like text (as `ros2 topic echo`
// prints them), driven by the type's ros2idl schema text alone (idl_types.hpp). Pure C++17.
//
// Samples: a 4-byte encapsulation header, CDR_LE (00 01) or CDR_BE (00 00), options ignored,
// then classic CDR (XCDR1, what Fast DDS 2.9 writes): primitives aligned to their size (8-byte
// ones to 8), relative to the first byte after the encapsulation header; string: uint32 length
// including the NUL, then the bytes; sequence: uint32 count, then the elements; enum: uint32.
// Bytes after the last field are ignored.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "magpie/cdr/idl_types.hpp"

namespace magpie::cdr {

struct PrintOptions {
  // Arrays and sequences longer than this print their first max_array_items elements then
  // "... (M more)"; uint8 and octet ones print as "<M bytes>". 0: print every element.
  size_t max_array_items = 16;
  // "a.b.c" or "tracks[1].color": print only that field, as `ros2 topic echo --field` does (a
  // leaf as its bare value, a struct as its fields, unindented). Empty: the whole sample.
  std::string field;
};

// Prints the sample `data[0, size)` of type `root_type` (any name Find accepts) into `out`
// (replaced), one "name: value" line per field:
//   header:
//     stamp:
//       sec: 1234
//     frame_id: "world"
//   k: [500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0]
//   covariance: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, ..., 7.5, ... (20 more)]
//   data: <921600 bytes>
//   tracks:
//   - id: 10
//     color: "red"
// Nested structs are indented by 2, sequences and arrays of primitives or strings print inline
// as [a, b], of structs as "- " items (empty: []); strings quoted with C escapes; floats in the
// shortest text that reads back to the same value (always with a '.' or an exponent: "8.0"),
// nan, inf, -inf; booleans true/false; char as 'c'; enums by enumerator name.
// Returns false with `error` on an unknown type ("unknown type 'foo/msg/Bar'"), a bad `field`,
// or a malformed sample: "sample ends at byte 14 inside field header.frame_id (needs 4 bytes at
// byte 12)" (byte offsets count from data[0], the encapsulation header included), "invalid
// boolean 7 at byte 40 in field has_claim", a sequence longer than its bound. Never reads outside
// data[0, size). On failure `out` holds the lines printed before the error.
bool PrintCdr(const IdlTypes& types, const std::string& root_type, const uint8_t* data,
              size_t size, const PrintOptions& options, std::string* out, std::string* error);

}  // namespace magpie::cdr
