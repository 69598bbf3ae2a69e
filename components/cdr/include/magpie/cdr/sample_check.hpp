// Whether a serialized sample is one its type allows, checked on the wire bytes before anything
// deserialises them: the receiver's guard against a peer (faulty, or not ours) that sends what
// our generated code would accept and act on, or would throw on.
//
// A sample passes when it is well-formed classic CDR of its type (the layout of cdr_printer.hpp:
// 4-byte encapsulation header, CDR_LE or CDR_BE, every read inside the sample) and
//   - every sequence<T, N> holds at most N elements and every string<N> at most N characters
//     (the IDL bounds, which the generated code does not enforce on receipt);
//   - every @key string holds at most `key_string_limit` characters (Fast DDS 2.9's generated
//     key code serialises keys into a fixed buffer of 255 + NUL and throws past it);
//   - every boolean is 0 or 1 and every enum value names an enumerator;
//   - with `finite_floats`, every float and double is finite (no NaN, no infinity).
// Bytes after the last field are ignored (as the generated code ignores them).
//
// Compiled once per type into a flat node table; Check() allocates nothing when it passes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "magpie/cdr/idl_types.hpp"

namespace magpie::cdr {

struct CheckOptions {
  bool finite_floats = true;
  uint64_t key_string_limit = 255;  // 0: no limit
};

class SampleCheck {
 public:
  // Compiles the checks of `root_type` (any name IdlTypes::Find accepts). False with `error`
  // ("unknown type 'foo/msg/Bar'") if it is not defined. Keeps no reference to `types`.
  bool Compile(const IdlTypes& types, const std::string& root_type, const CheckOptions& options,
               std::string* error);
  bool compiled() const { return !nodes_.empty(); }
  const std::string& type_name() const { return type_name_; }

  // True if data[0, size) passes. Otherwise false, with `why` (when not null) naming the field
  // and what is wrong: "field tracks has 100000 elements, more than its bound 64",
  // "field pose.pose.position.x is nan", "sample ends at byte 14 inside field header.frame_id".
  bool Check(const uint8_t* data, size_t size, std::string* why) const;

 private:
  enum class Op : uint8_t { kPrimitive, kBool, kEnum, kFloat, kDouble, kString, kSequence, kArray, kStruct };
  struct Node {
    Op op = Op::kPrimitive;
    uint8_t size = 0;        // primitives: bytes (also the alignment)
    bool key = false;        // a @key field (strings: key_string_limit applies)
    uint64_t bound = 0;      // string, sequence: max (0 unbounded); array: element count; enum: enumerators
    uint32_t element = 0;    // sequence, array: the element's node
    uint64_t min_size = 0;   // the fewest wire bytes one value takes (sequence elements: count check)
    bool flat = false;       // sequence/array of primitives that need no per-element check
    uint32_t first = 0, count = 0;  // struct: its fields are field_nodes_[first, first + count)
    std::string name;        // field name, for messages
  };
  class Walker;
  uint32_t Add(const Type& type, const std::string& name, bool key, int depth, std::string* error);

  std::vector<Node> nodes_;
  std::vector<uint32_t> field_nodes_;
  uint32_t root_ = 0;
  CheckOptions options_;
  std::string type_name_;
};

}  // namespace magpie::cdr
