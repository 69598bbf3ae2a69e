// The IDL subset of the types' ros2idl schema texts (magpie/msgs/schemas.hpp, the schemas
// the recorder writes into MCAP files), parsed into resolved definitions: what the spy's
// printer and the runtime's sample checks walk a serialized sample with. Pure C++17: no DDS,
// no generated code.
//
// Schema subset: modules, structs (annotations are skipped, @key marks its field Field::key),
// const (integer constants may be used as bounds), typedef (ROS 2's rosidl writes
// `typedef double double__9[9];`), enum; types boolean, octet, char,
// int8..uint64 (and short/long/long long/unsigned ...), float, double, string, string<N>,
// sequence<T>, sequence<T, N>, arrays `T name[N][M]`, structs and enums by (scoped) name.
// The ros2idl separators (a line of '=' and "IDL: pkg/msg/Type") and preprocessor lines are
// skipped. union, wstring, wchar, long double, fixed, map, struct inheritance: parse error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace magpie::cdr {

struct Struct;
struct Enum;

// A type as the schema spells it, with names resolved.
struct Type {
  enum class Kind {
    kBool, kOctet, kChar, kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64, kUint64,
    kFloat, kDouble,
    kString,    // bound: max length, 0 unbounded
    kSequence,  // element; bound: max count, 0 unbounded
    kArray,     // element; bound: element count (T a[2][3]: array 2 of array 3 of T)
    kStruct,    // struct_def
    kEnum,      // enum_def
    kName,      // an unresolved name: only while parsing
  };
  Kind kind = Kind::kInt32;
  uint64_t bound = 0;
  std::shared_ptr<const Type> element;
  std::string name;  // kStruct, kEnum: scoped name "std_msgs::msg::Header"; kName: as written
  const Struct* struct_def = nullptr;
  const Enum* enum_def = nullptr;
};

struct Field {
  std::string name;
  std::shared_ptr<const Type> type;
  bool key = false;  // @key
};

struct Struct {
  std::string name;  // scoped: "nav_msgs::msg::Odometry"
  std::vector<Field> fields;
};

struct Enum {
  std::string name;                      // scoped
  std::vector<std::string> enumerators;  // value i is enumerators[i]
};

// IDL spelling of a type: "double[9]", "sequence<geometry_msgs::msg::Point, 64>".
std::string TypeToString(const Type& type);

// The types defined by one or more schema texts.
class IdlTypes {
 public:
  IdlTypes() = default;
  IdlTypes(const IdlTypes&) = delete;
  IdlTypes& operator=(const IdlTypes&) = delete;
  IdlTypes(IdlTypes&&) = default;
  IdlTypes& operator=(IdlTypes&&) = default;

  // Adds the definitions of `ros2idl` (a type defined twice keeps its first definition).
  // Returns false with `error` naming the line ("schema line 12 (std_msgs/msg/Header):
  // expected ';' after field frame_id, got '}'") on a syntax error or unsupported construct,
  // and for a field whose type is defined nowhere ("unknown type 'foo::msg::Bar' of field
  // pkg::msg::Type.bar"). On failure the object is left as it was before the call.
  bool Parse(const std::string& ros2idl, std::string* error);

  // A struct by ROS name "pkg/msg/Type", scoped name "pkg::msg::Type" (leading "::" allowed)
  // or DDS name "pkg::msg::dds_::Type_"; nullptr if not defined.
  const Struct* Find(const std::string& name) const;

  // Every struct, in definition order (the first one of a ros2idl text is its root type).
  const std::vector<const Struct*>& Structs() const { return order_; }

 private:
  struct Typedef {
    std::shared_ptr<const Type> type;
    std::string scope;
  };
  std::map<std::string, std::unique_ptr<Struct>> structs_;
  std::vector<const Struct*> order_;
  std::map<std::string, std::unique_ptr<Enum>> enums_;
  std::map<std::string, Typedef> typedefs_;
  std::map<std::string, int64_t> int_consts_;

  friend class IdlParser;
};

}  // namespace magpie::cdr
