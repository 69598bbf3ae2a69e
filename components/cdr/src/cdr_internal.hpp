// Helpers shared by the schema parser, the printer and the sample checks (not installed).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "magpie/cdr/idl_types.hpp"

namespace magpie::cdr::internal {

using Kind = Type::Kind;

constexpr uint64_t kMaxArrayElements = uint64_t{1} << 32;  // elements of one array type
constexpr uint64_t kSizeCap = uint64_t{1} << 62;           // saturation of minimum wire sizes
constexpr int kMaxSampleNesting = 100;                      // structs within structs while decoding

inline bool IsPrimitive(Kind k) { return k <= Kind::kDouble || k == Kind::kEnum; }

inline size_t PrimitiveSize(Kind k) {
  switch (k) {
    case Kind::kBool:
    case Kind::kOctet:
    case Kind::kChar:
    case Kind::kInt8:
    case Kind::kUint8:
      return 1;
    case Kind::kInt16:
    case Kind::kUint16:
      return 2;
    case Kind::kInt32:
    case Kind::kUint32:
    case Kind::kFloat:
    case Kind::kEnum:
      return 4;
    case Kind::kInt64:
    case Kind::kUint64:
    case Kind::kDouble:
      return 8;
    default:
      return 0;
  }
}

inline const char* PrimitiveName(Kind k) {
  switch (k) {
    case Kind::kBool: return "boolean";
    case Kind::kOctet: return "octet";
    case Kind::kChar: return "char";
    case Kind::kInt8: return "int8";
    case Kind::kUint8: return "uint8";
    case Kind::kInt16: return "int16";
    case Kind::kUint16: return "uint16";
    case Kind::kInt32: return "int32";
    case Kind::kUint32: return "uint32";
    case Kind::kInt64: return "int64";
    case Kind::kUint64: return "uint64";
    case Kind::kFloat: return "float";
    case Kind::kDouble: return "double";
    default: return "?";
  }
}

// Whether values of this type print on one line ([a, b, c]) rather than as a block.
inline bool IsInline(const Type& t) {
  if (t.kind == Kind::kSequence || t.kind == Kind::kArray) return IsInline(*t.element);
  return t.kind != Kind::kStruct;
}

inline bool IsIdentStart(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
inline bool IsDigit(char c) { return c >= '0' && c <= '9'; }
inline bool IsIdentChar(char c) { return IsIdentStart(c) || IsDigit(c); }

inline std::string FormatUnsigned(uint64_t v) { return std::to_string(v); }

}  // namespace magpie::cdr::internal
