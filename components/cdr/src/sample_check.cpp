#include "magpie/cdr/sample_check.hpp"

#include <cmath>
#include <cstring>

#include "cdr_internal.hpp"

namespace magpie::cdr {

using namespace internal;

uint32_t SampleCheck::Add(const Type& t, const std::string& name, bool key, int depth, std::string* error) {
  if (depth > kMaxSampleNesting) {
    *error = "type nesting deeper than " + std::to_string(kMaxSampleNesting) + " levels";
    return 0;
  }
  const uint32_t index = static_cast<uint32_t>(nodes_.size());
  nodes_.emplace_back();
  Node n;
  n.name = name;
  n.key = key;
  switch (t.kind) {
    case Kind::kBool:
      n.op = Op::kBool;
      n.size = 1;
      n.min_size = 1;
      break;
    case Kind::kFloat:
    case Kind::kDouble:
      n.op = options_.finite_floats ? (t.kind == Kind::kFloat ? Op::kFloat : Op::kDouble) : Op::kPrimitive;
      n.size = static_cast<uint8_t>(PrimitiveSize(t.kind));
      n.min_size = n.size;
      break;
    case Kind::kEnum:
      n.op = Op::kEnum;
      n.size = 4;
      n.min_size = 4;
      n.bound = t.enum_def ? t.enum_def->enumerators.size() : 0;
      break;
    case Kind::kString:
      n.op = Op::kString;
      n.bound = t.bound;
      n.min_size = 4;
      break;
    case Kind::kSequence:
    case Kind::kArray: {
      n.op = t.kind == Kind::kSequence ? Op::kSequence : Op::kArray;
      n.bound = t.bound;
      const uint32_t e = Add(*t.element, std::string(), false, depth + 1, error);
      if (!error->empty()) return 0;
      n.element = e;
      n.flat = nodes_[e].op == Op::kPrimitive;
      const uint64_t em = nodes_[e].min_size;
      n.min_size = n.op == Op::kSequence ? 4 : (em != 0 && n.bound > kSizeCap / em ? kSizeCap : n.bound * em);
      break;
    }
    case Kind::kStruct: {
      n.op = Op::kStruct;
      std::vector<uint32_t> fields;
      uint64_t sum = 0;
      for (const Field& f : t.struct_def->fields) {
        const uint32_t c = Add(*f.type, f.name, f.key, depth + 1, error);
        if (!error->empty()) return 0;
        fields.push_back(c);
        sum = std::min(kSizeCap, sum + nodes_[c].min_size);
      }
      n.first = static_cast<uint32_t>(field_nodes_.size());
      n.count = static_cast<uint32_t>(fields.size());
      field_nodes_.insert(field_nodes_.end(), fields.begin(), fields.end());
      n.min_size = sum;
      break;
    }
    default:  // integers, char, octet
      n.op = Op::kPrimitive;
      n.size = static_cast<uint8_t>(PrimitiveSize(t.kind));
      n.min_size = n.size;
      break;
  }
  nodes_[index] = std::move(n);
  return index;
}

bool SampleCheck::Compile(const IdlTypes& types, const std::string& root_type, const CheckOptions& options,
                          std::string* error) {
  nodes_.clear();
  field_nodes_.clear();
  options_ = options;
  const Struct* root = types.Find(root_type);
  if (root == nullptr) {
    *error = "unknown type '" + root_type + "'";
    return false;
  }
  Type t;
  t.kind = Kind::kStruct;
  t.struct_def = root;
  t.name = root->name;
  std::string e;
  root_ = Add(t, std::string(), false, 0, &e);
  if (!e.empty()) {
    nodes_.clear();
    *error = root_type + ": " + e;
    return false;
  }
  type_name_ = root->name;
  return true;
}

// One pass over a sample. On failure the message is built from the innermost node outwards
// (only then: passing samples cost no text).
class SampleCheck::Walker {
 public:
  Walker(const SampleCheck& c, const uint8_t* data, size_t size) : c_(c), data_(data), size_(size) {}

  bool Run(std::string* why) {
    why_ = why;
    if (size_ < 4) return Fail("sample of " + std::to_string(size_) + " bytes has no encapsulation header");
    if (data_[0] != 0 || data_[1] > 1) {
      return Fail("encapsulation " + std::to_string(data_[0]) + " " + std::to_string(data_[1]) +
                  " is not classic CDR (00 00 or 00 01)");
    }
    little_ = data_[1] == 1;
    pos_ = 4;
    if (Value(c_.nodes_[c_.root_])) return true;
    if (why_ && !path_.empty()) *why_ = "field " + path_ + " " + *why_;
    return false;
  }

 private:
  bool Fail(std::string message) {
    if (why_) *why_ = std::move(message);
    return false;
  }
  // Called on the way out of a failed field: prepends its name to the path.
  bool In(const Node& n) {
    if (why_ && !n.name.empty()) path_ = path_.empty() ? n.name : n.name + (path_[0] == '[' ? "" : ".") + path_;
    return false;
  }
  bool InIndex(uint64_t i) {
    if (why_) path_ = "[" + std::to_string(i) + "]" + (path_.empty() || path_[0] == '[' ? "" : ".") + path_;
    return false;
  }
  bool Need(size_t n, size_t align) {
    const size_t rel = pos_ - 4;
    const size_t pad = (align - (rel & (align - 1))) & (align - 1);  // align: 1, 2, 4 or 8
    if (pad > size_ - pos_ || n > size_ - pos_ - pad) {
      return Fail("is cut: the sample ends at byte " + std::to_string(size_) + ", " + std::to_string(n) +
                  " bytes needed at byte " + std::to_string(pos_ + pad));
    }
    pos_ += pad;
    return true;
  }
  uint64_t Load(size_t at, size_t n) const {
    uint64_t v = 0;
    if (little_ && kHostLittle) {  // the common case: one unaligned load
      std::memcpy(&v, data_ + at, n);
      return v;
    }
    for (size_t i = 0; i < n; ++i) {
      const uint64_t b = data_[at + i];
      v = little_ ? v | (b << (8 * i)) : (v << 8) | b;
    }
    return v;
  }
  static constexpr bool kHostLittle = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
  bool Scalar(const Node& n, size_t at) {
    switch (n.op) {
      case Op::kBool: {
        const uint8_t b = data_[at];
        if (b > 1) return Fail("is " + std::to_string(b) + ", not a boolean (0 or 1)");
        return true;
      }
      case Op::kEnum: {
        const uint64_t v = Load(at, 4);
        if (v >= n.bound) {
          return Fail("is " + std::to_string(v) + ", not one of its " + std::to_string(n.bound) + " enumerators");
        }
        return true;
      }
      case Op::kFloat: {
        const uint32_t bits = static_cast<uint32_t>(Load(at, 4));
        float f;
        std::memcpy(&f, &bits, sizeof f);
        if (!std::isfinite(f)) return Fail(std::string("is ") + (std::isnan(f) ? "nan" : "infinite"));
        return true;
      }
      case Op::kDouble: {
        const uint64_t bits = Load(at, 8);
        double d;
        std::memcpy(&d, &bits, sizeof d);
        if (!std::isfinite(d)) return Fail(std::string("is ") + (std::isnan(d) ? "nan" : "infinite"));
        return true;
      }
      default:
        return true;
    }
  }
  bool Value(const Node& n) {
    switch (n.op) {
      case Op::kPrimitive:
      case Op::kBool:
      case Op::kEnum:
      case Op::kFloat:
      case Op::kDouble:
        if (!Need(n.size, n.size) || !Scalar(n, pos_)) return In(n);
        pos_ += n.size;
        return true;
      case Op::kString: {
        if (!Need(4, 4)) return In(n);
        const uint64_t len = Load(pos_, 4);
        pos_ += 4;
        if (len > size_ - pos_) {
          Fail("is cut: a string of " + std::to_string(len) + " bytes at byte " + std::to_string(pos_) +
               ", the sample ends at byte " + std::to_string(size_));
          return In(n);
        }
        const uint64_t chars = len > 0 && data_[pos_ + len - 1] == 0 ? len - 1 : len;
        if (n.bound != 0 && chars > n.bound) {
          Fail("has " + std::to_string(chars) + " characters, more than its bound " + std::to_string(n.bound));
          return In(n);
        }
        if (n.key && c_.options_.key_string_limit != 0 && chars > c_.options_.key_string_limit) {
          Fail("(a key) has " + std::to_string(chars) + " characters, more than the " +
               std::to_string(c_.options_.key_string_limit) + " a key may hold");
          return In(n);
        }
        pos_ += len;
        return true;
      }
      case Op::kSequence:
      case Op::kArray: {
        uint64_t count = n.bound;
        if (n.op == Op::kSequence) {
          if (!Need(4, 4)) return In(n);
          count = Load(pos_, 4);
          pos_ += 4;
          if (n.bound != 0 && count > n.bound) {
            Fail("has " + std::to_string(count) + " elements, more than its bound " + std::to_string(n.bound));
            return In(n);
          }
        }
        const Node& e = c_.nodes_[n.element];
        const uint64_t left = size_ - pos_;
        if (e.min_size == 0 ? count > (uint64_t{1} << 20) : count > left / e.min_size) {
          Fail("is cut: " + std::to_string(count) + " elements of at least " + std::to_string(e.min_size) +
               " bytes from byte " + std::to_string(pos_) + ", the sample ends at byte " + std::to_string(size_));
          return In(n);
        }
        if (count == 0) return true;
        if (n.flat) {  // contiguous primitives: aligned once, no per-element check
          if (!Need(count * e.size, e.size)) return In(n);
          pos_ += count * e.size;
          return true;
        }
        const bool scalar = e.op == Op::kBool || e.op == Op::kEnum || e.op == Op::kFloat || e.op == Op::kDouble;
        if (scalar) {
          if (!Need(count * e.size, e.size)) return In(n);
          for (uint64_t i = 0; i < count; ++i) {
            if (!Scalar(e, pos_ + i * e.size)) {
              InIndex(i);
              return In(n);
            }
          }
          pos_ += count * e.size;
          return true;
        }
        for (uint64_t i = 0; i < count; ++i) {
          if (!Value(e)) {
            InIndex(i);
            return In(n);
          }
        }
        return true;
      }
      case Op::kStruct:
        for (uint32_t i = 0; i < n.count; ++i) {
          if (!Value(c_.nodes_[c_.field_nodes_[n.first + i]])) return In(n);
        }
        return true;
    }
    return true;
  }

  const SampleCheck& c_;
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  bool little_ = true;
  std::string* why_ = nullptr;
  std::string path_;
};

bool SampleCheck::Check(const uint8_t* data, size_t size, std::string* why) const {
  if (nodes_.empty()) {
    if (why) *why = "no type compiled";
    return false;
  }
  Walker w(*this, data, size);
  return w.Run(why);
}

}  // namespace magpie::cdr
