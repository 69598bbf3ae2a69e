// The CDR walker that prints a sample while it checks every read against the sample's end.
#include "magpie/cdr/cdr_printer.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "cdr_internal.hpp"

namespace magpie::cdr {

using namespace internal;

// ---------------------------------------------------------------------------------------------
// Printer.

namespace {

struct Step {
  std::string name;  // a field, or empty for an index
  bool is_index = false;
  uint64_t index = 0;
};

bool ParseFieldPath(const std::string& path, std::vector<Step>* steps, std::string* error) {
  size_t i = 0;
  const auto bad = [&](const std::string& why) {
    *error = "field '" + path + "': " + why + " at character " + std::to_string(i + 1);
    return false;
  };
  while (i < path.size()) {
    size_t j = i;
    while (j < path.size() && IsIdentChar(path[j])) ++j;
    if (j == i) return bad("expected a field name");
    steps->push_back(Step{path.substr(i, j - i), false, 0});
    i = j;
    while (i < path.size() && path[i] == '[') {
      j = i + 1;
      while (j < path.size() && IsDigit(path[j])) ++j;
      uint64_t index = 0;
      if (j == i + 1 || j >= path.size() || path[j] != ']' ||
          std::from_chars(path.data() + i + 1, path.data() + j, index).ec != std::errc()) {
        ++i;
        return bad("expected an index and ']'");
      }
      steps->push_back(Step{"", true, index});
      i = j + 1;
    }
    if (i == path.size()) break;
    if (path[i] != '.') return bad("expected '.' or '['");
    ++i;
    if (i == path.size()) return bad("expected a field name");
  }
  return true;
}

bool CheckFieldPath(const Struct& root, const std::string& path, const std::vector<Step>& steps,
                    std::string* error) {
  Type root_type;
  root_type.kind = Kind::kStruct;
  root_type.name = root.name;
  root_type.struct_def = &root;
  const Type* cur = &root_type;
  std::string walked;
  for (const Step& step : steps) {
    const std::string what = walked.empty() ? root.name : walked;
    if (!step.is_index) {
      if (cur->kind != Kind::kStruct) {
        *error = "field '" + path + "': " + what + " is a " + TypeToString(*cur) +
                 ", it has no field '" + step.name + "'";
        if (cur->kind == Kind::kSequence || cur->kind == Kind::kArray) {
          *error += " (select an element first: " + what + "[0]." + step.name + ")";
        }
        return false;
      }
      const Field* found = nullptr;
      for (const Field& f : cur->struct_def->fields) {
        if (f.name == step.name) found = &f;
      }
      if (!found) {
        std::string names;
        for (const Field& f : cur->struct_def->fields)
          names += (names.empty() ? "" : ", ") + f.name;
        *error = "field '" + path + "': no field '" + step.name + "' in " + what + " (" +
                 cur->struct_def->name + ": " + names + ")";
        return false;
      }
      cur = found->type.get();
      walked += (walked.empty() ? "" : ".") + step.name;
    } else {
      if (cur->kind != Kind::kSequence && cur->kind != Kind::kArray) {
        *error = "field '" + path + "': " + what + " is a " + TypeToString(*cur) +
                 ", not an array or sequence";
        return false;
      }
      if (cur->kind == Kind::kArray && step.index >= cur->bound) {
        *error = "field '" + path + "': index " + FormatUnsigned(step.index) + " out of range, " +
                 what + " has " + FormatUnsigned(cur->bound) + " elements";
        return false;
      }
      cur = cur->element.get();
      walked += "[" + FormatUnsigned(step.index) + "]";
    }
  }
  return true;
}

template <class F>
std::string FormatFloat(F v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip text
  std::string s(buf, r.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

void AppendQuoted(const uint8_t* p, size_t n, char quote, std::string* s) {
  *s += quote;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char c = p[i];
    switch (c) {
      case '\\': *s += "\\\\"; break;
      case '\n': *s += "\\n"; break;
      case '\t': *s += "\\t"; break;
      case '\r': *s += "\\r"; break;
      default:
        if (c == static_cast<unsigned char>(quote)) {
          *s += '\\';
          *s += quote;
        } else if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\x%02x", c);
          *s += buf;
        } else {
          *s += static_cast<char>(c);
        }
    }
  }
  *s += quote;
}

class Decoder {
 public:
  Decoder(const uint8_t* data, size_t size, const PrintOptions& options,
          const std::vector<Step>& steps, std::string* out)
      : data_(data), size_(size), options_(options), steps_(steps), out_(out) {}

  bool Run(const Struct& root) {
    if (size_ < 4) {
      error_ = "sample ends at byte " + std::to_string(size_) +
               " inside the encapsulation header (4 bytes)";
      return false;
    }
    if (data_[0] != 0 || data_[1] > 1) {
      static const char* const kNames[] = {"CDR_BE", "CDR_LE", "PL_CDR_BE", "PL_CDR_LE",
                                           "?", "?", "CDR2_BE", "CDR2_LE", "PL_CDR2_BE",
                                           "PL_CDR2_LE", "D_CDR2_BE", "D_CDR2_LE"};
      char buf[80];
      std::snprintf(buf, sizeof buf, "unsupported encapsulation 0x%02x%02x", data_[0], data_[1]);
      error_ = buf;
      if (data_[0] == 0 && data_[1] < 12 && data_[1] != 4 && data_[1] != 5) {
        error_ += std::string(" (") + kNames[data_[1]] + ")";
      }
      error_ += ": only classic CDR is read (CDR_LE 0x0001, CDR_BE 0x0000)";
      return false;
    }
    little_ = data_[1] == 1;
    pos_ = 4;
    Type root_type;
    root_type.kind = Kind::kStruct;
    root_type.name = root.name;
    root_type.struct_def = &root;
    return Walk(root_type, steps_.empty() ? Where{Mode::kRoot, 0, nullptr, 0}
                                          : Where{Mode::kNavigate, 0, nullptr, 0});
  }

  const std::string& error() const { return error_; }

 private:
  enum class Mode { kSilent, kNavigate, kRoot, kField, kItem };
  // How a value is printed: not at all (kSilent), not yet (kNavigate: on the way to the selected
  // field, steps_[sel] next), bare (kRoot), as "name: value" (kField) or as a "- " item (kItem).
  struct Where {
    Mode mode;
    int indent;
    const std::string* name;
    size_t sel;
  };
  static bool Emits(const Where& w) {
    return w.mode == Mode::kRoot || w.mode == Mode::kField || w.mode == Mode::kItem;
  }

  // --- output

  void Line(int indent, const std::string& text) {
    std::string line(static_cast<size_t>(indent), ' ');
    for (int col : dashes_) {
      if (col + 1 < indent) line[static_cast<size_t>(col)] = '-';
    }
    dashes_.clear();
    *out_ += line;
    *out_ += text;
    *out_ += '\n';
  }
  void Emit(const Where& w, const std::string& value) {
    switch (w.mode) {
      case Mode::kRoot: Line(w.indent, value); break;
      case Mode::kField: Line(w.indent, *w.name + ": " + value); break;
      case Mode::kItem:
        dashes_.push_back(w.indent);
        Line(w.indent + 2, value);
        break;
      default: break;
    }
  }
  // Starts a block (a struct's fields or a list's items); returns the indent of its lines.
  int OpenBlock(const Where& w, bool list) {
    switch (w.mode) {
      case Mode::kField:
        Line(w.indent, *w.name + ":");
        return list ? w.indent : w.indent + 2;
      case Mode::kItem:
        dashes_.push_back(w.indent);
        return w.indent + 2;
      default:
        return w.indent;
    }
  }

  // --- reading

  bool Fail(const std::string& message) {
    error_ = message;
    return false;
  }
  std::string Inside() const { return path_.empty() ? "the sample" : "field " + path_; }
  bool Truncated(const std::string& detail) {
    return Fail("sample ends at byte " + std::to_string(size_) + " inside " + Inside() + " (" +
                detail + ")");
  }
  // Aligns to `align` (relative to the end of the encapsulation header) and checks that `n`
  // bytes follow.
  bool Need(uint64_t n, size_t align) {
    if (align == 0) align = 1;
    const size_t rel = pos_ - 4;
    const size_t pad = (align - rel % align) % align;
    if (pad > size_ - pos_ || n > size_ - pos_ - pad) {
      return Truncated("needs " + FormatUnsigned(n) + " bytes at byte " +
                       std::to_string(pos_ + pad));
    }
    pos_ += pad;
    return true;
  }
  uint64_t Load(size_t at, size_t n) const {
    uint64_t v = 0;
    for (size_t i = 0; i < n; ++i) {
      const uint64_t b = data_[at + i];
      v = little_ ? v | (b << (8 * i)) : (v << 8) | b;
    }
    return v;
  }

  uint64_t Shown(uint64_t count) const {
    return options_.max_array_items == 0 || count < options_.max_array_items
               ? count
               : options_.max_array_items;
  }

  uint64_t MinSize(const Type& t) {
    switch (t.kind) {
      case Kind::kString:
      case Kind::kSequence:
        return 4;
      case Kind::kArray: {
        const uint64_t e = MinSize(*t.element);
        return e != 0 && t.bound > kSizeCap / e ? kSizeCap : t.bound * e;
      }
      case Kind::kStruct: {
        auto it = min_sizes_.find(t.struct_def);
        if (it != min_sizes_.end()) return it->second;
        uint64_t sum = 0;
        for (const Field& f : t.struct_def->fields)
          sum = std::min(kSizeCap, sum + MinSize(*f.type));
        min_sizes_[t.struct_def] = sum;
        return sum;
      }
      default:
        return PrimitiveSize(t.kind);
    }
  }

  // The element count of an array or sequence (reading a sequence's count), checked against
  // the sequence's bound and against what the rest of the sample can hold.
  bool ReadCount(const Type& t, uint64_t* count) {
    if (t.kind == Kind::kArray) {
      *count = t.bound;
    } else {
      if (!Need(4, 4)) return false;
      *count = Load(pos_, 4);
      pos_ += 4;
      if (t.bound != 0 && *count > t.bound) {
        return Fail("field " + path_ + " has " + FormatUnsigned(*count) +
                    " elements, more than its bound " + FormatUnsigned(t.bound) + " (byte " +
                    std::to_string(pos_ - 4) + ")");
      }
    }
    const uint64_t min = MinSize(*t.element);
    const uint64_t left = size_ - pos_;
    if (min == 0 ? *count > (uint64_t{1} << 20) : *count > left / min) {
      return Truncated(FormatUnsigned(*count) + " elements of at least " + FormatUnsigned(min) +
                       " bytes from byte " + std::to_string(pos_));
    }
    return true;
  }

  // A primitive at data_[at]; appended to `s` unless null.
  bool FormatPrimitive(const Type& t, size_t at, std::string* s) {
    const size_t n = PrimitiveSize(t.kind);
    const uint64_t raw = Load(at, n);
    if (t.kind == Kind::kBool && raw > 1) {
      return Fail("invalid boolean " + FormatUnsigned(raw) + " at byte " + std::to_string(at) +
                  " in field " + path_);
    }
    if (!s) return true;
    switch (t.kind) {
      case Kind::kBool: *s += raw ? "true" : "false"; break;
      case Kind::kChar: {
        const uint8_t c = static_cast<uint8_t>(raw);
        AppendQuoted(&c, 1, '\'', s);
        break;
      }
      case Kind::kInt8: *s += std::to_string(static_cast<int8_t>(raw)); break;
      case Kind::kInt16: *s += std::to_string(static_cast<int16_t>(raw)); break;
      case Kind::kInt32: *s += std::to_string(static_cast<int32_t>(raw)); break;
      case Kind::kInt64: *s += std::to_string(static_cast<int64_t>(raw)); break;
      case Kind::kFloat: {
        const uint32_t bits = static_cast<uint32_t>(raw);
        float f;
        std::memcpy(&f, &bits, sizeof f);
        *s += FormatFloat(f);
        break;
      }
      case Kind::kDouble: {
        double d;
        std::memcpy(&d, &raw, sizeof d);
        *s += FormatFloat(d);
        break;
      }
      case Kind::kEnum:
        if (t.enum_def && raw < t.enum_def->enumerators.size()) {
          *s += t.enum_def->enumerators[raw];
        } else {
          *s += FormatUnsigned(raw);
        }
        break;
      default: *s += FormatUnsigned(raw); break;
    }
    return true;
  }

  // `count` primitives, aligned once (they are contiguous after that).
  bool ReadPrimitives(const Type& elem, uint64_t count, uint64_t shown, std::string* s) {
    const size_t n = PrimitiveSize(elem.kind);
    if (!Need(count * n, n)) return false;  // count * n: count <= bytes left (ReadCount)
    for (uint64_t i = 0; i < count; ++i) {
      if (i < shown && s) {
        if (i) *s += ", ";
        if (!FormatPrimitive(elem, pos_ + i * n, s)) return false;
      } else if (elem.kind == Kind::kBool) {
        if (!FormatPrimitive(elem, pos_ + i * n, nullptr)) return false;
      } else {
        break;
      }
    }
    pos_ += count * n;
    return true;
  }

  bool ReadString(std::string* s) {
    if (!Need(4, 4)) return false;
    const uint64_t len = Load(pos_, 4);
    pos_ += 4;
    if (len > size_ - pos_) {
      return Truncated("string of " + FormatUnsigned(len) + " bytes at byte " +
                       std::to_string(pos_));
    }
    if (s) {
      size_t n = len;
      if (n > 0 && data_[pos_ + n - 1] == 0) --n;
      AppendQuoted(data_ + pos_, n, '"', s);
    }
    pos_ += len;
    return true;
  }

  bool ReadScalar(const Type& t, std::string* s) {
    if (t.kind == Kind::kString) return ReadString(s);
    const size_t n = PrimitiveSize(t.kind);
    if (!Need(n, n)) return false;
    if (!FormatPrimitive(t, pos_, s)) return false;
    pos_ += n;
    return true;
  }

  void PushIndex(uint64_t i) { path_ += "[" + FormatUnsigned(i) + "]"; }

  // A value of an inline type (see IsInline); appended to `s` unless null.
  bool ReadInline(const Type& t, std::string* s) {
    if (t.kind != Kind::kSequence && t.kind != Kind::kArray) return ReadScalar(t, s);
    uint64_t count = 0;
    if (!ReadCount(t, &count)) return false;
    return FormatList(*t.element, count, s);
  }

  // The `count` elements of an inline list, as "[a, b, ... (M more)]" or "<M bytes>".
  bool FormatList(const Type& elem, uint64_t count, std::string* s) {
    const uint64_t shown = Shown(count);
    if (s && shown < count && (elem.kind == Kind::kUint8 || elem.kind == Kind::kOctet)) {
      if (!ReadPrimitives(elem, count, 0, nullptr)) return false;
      *s += "<" + FormatUnsigned(count) + " bytes>";
      return true;
    }
    if (s) *s += '[';
    if (IsPrimitive(elem.kind)) {
      if (!ReadPrimitives(elem, count, shown, s)) return false;
    } else {
      for (uint64_t i = 0; i < count; ++i) {
        const size_t mark = path_.size();
        PushIndex(i);
        std::string* target = s && i < shown ? s : nullptr;
        if (target && i) *s += ", ";
        if (!ReadInline(elem, target)) return false;
        path_.resize(mark);
      }
    }
    if (s && shown < count) *s += ", ... (" + FormatUnsigned(count - shown) + " more)";
    if (s) *s += ']';
    return true;
  }

  bool Walk(const Type& t, Where w) {
    if (w.mode == Mode::kNavigate && w.sel == steps_.size()) w = Where{Mode::kRoot, 0, nullptr, 0};
    if (depth_ >= kMaxSampleNesting) {
      return Fail("nesting deeper than 100 levels at field " + path_);
    }
    ++depth_;
    bool ok;
    if (t.kind == Kind::kStruct) {
      ok = WalkStruct(*t.struct_def, w);
    } else if (t.kind == Kind::kSequence || t.kind == Kind::kArray) {
      ok = WalkList(t, w);
    } else if (Emits(w)) {
      std::string s;
      ok = ReadScalar(t, &s);
      if (ok) Emit(w, s);
    } else {
      ok = ReadScalar(t, nullptr);
    }
    --depth_;
    return ok;
  }

  bool WalkStruct(const Struct& st, const Where& w) {
    const bool emit = Emits(w);
    if (emit && st.fields.empty()) {
      Emit(w, "{}");
      return true;
    }
    const int indent = emit ? OpenBlock(w, false) : 0;
    for (const Field& f : st.fields) {
      const size_t mark = path_.size();
      if (!path_.empty()) path_ += '.';
      path_ += f.name;
      Where child{Mode::kSilent, 0, nullptr, 0};
      if (emit) {
        child = Where{Mode::kField, indent, &f.name, 0};
      } else if (w.mode == Mode::kNavigate && !steps_[w.sel].is_index &&
                 steps_[w.sel].name == f.name) {
        child = Where{Mode::kNavigate, 0, nullptr, w.sel + 1};
      }
      if (!Walk(*f.type, child)) return false;
      path_.resize(mark);
    }
    return true;
  }

  bool WalkList(const Type& t, const Where& w) {
    uint64_t count = 0;
    if (!ReadCount(t, &count)) return false;
    const Type& elem = *t.element;
    if (w.mode == Mode::kNavigate) {
      const uint64_t index = steps_[w.sel].index;
      if (index >= count) {
        return Fail("field '" + options_.field + "': index " + FormatUnsigned(index) +
                    " out of range, " + path_ + " has " + FormatUnsigned(count) + " elements");
      }
      const Where selected{Mode::kNavigate, 0, nullptr, w.sel + 1};
      if (IsPrimitive(elem.kind)) {
        const size_t n = PrimitiveSize(elem.kind);
        if (!Need(count * n, n)) return false;
        const size_t start = pos_;
        if (!ReadPrimitives(elem, count, 0, nullptr)) return false;  // checks booleans
        pos_ = start + index * n;
        const size_t mark = path_.size();
        PushIndex(index);
        if (!Walk(elem, selected)) return false;
        path_.resize(mark);
        pos_ = start + count * n;
        return true;
      }
      for (uint64_t i = 0; i < count; ++i) {
        const size_t mark = path_.size();
        PushIndex(i);
        if (!Walk(elem, i == index ? selected : Where{Mode::kSilent, 0, nullptr, 0})) return false;
        path_.resize(mark);
      }
      return true;
    }
    if (IsInline(elem)) {
      std::string s;
      if (!FormatList(elem, count, Emits(w) ? &s : nullptr)) return false;
      if (Emits(w)) Emit(w, s);
      return true;
    }
    if (!Emits(w)) {
      for (uint64_t i = 0; i < count; ++i) {
        const size_t mark = path_.size();
        PushIndex(i);
        if (!Walk(elem, Where{Mode::kSilent, 0, nullptr, 0})) return false;
        path_.resize(mark);
      }
      return true;
    }
    if (count == 0) {
      Emit(w, "[]");
      return true;
    }
    const int indent = OpenBlock(w, true);
    const uint64_t shown = Shown(count);
    for (uint64_t i = 0; i < count; ++i) {
      const size_t mark = path_.size();
      PushIndex(i);
      const Where item = i < shown ? Where{Mode::kItem, indent, nullptr, 0}
                                   : Where{Mode::kSilent, 0, nullptr, 0};
      if (!Walk(elem, item)) return false;
      path_.resize(mark);
    }
    if (shown < count) Line(indent, "- ... (" + FormatUnsigned(count - shown) + " more)");
    return true;
  }

  const uint8_t* data_;
  size_t size_;
  const PrintOptions& options_;
  const std::vector<Step>& steps_;
  std::string* out_;
  std::string error_;
  bool little_ = true;
  size_t pos_ = 0;
  int depth_ = 0;
  std::string path_;          // the field being read: "tracks[1].color"
  std::vector<int> dashes_;   // columns of "- " item markers the next line starts with
  std::map<const Struct*, uint64_t> min_sizes_;
};

}  // namespace

bool PrintCdr(const IdlTypes& types, const std::string& root_type, const uint8_t* data,
              size_t size, const PrintOptions& options, std::string* out, std::string* error) {
  out->clear();
  const Struct* root = types.Find(root_type);
  if (!root) {
    std::string known;
    size_t listed = 0;
    for (const Struct* s : types.Structs()) {
      if (listed++ == 8) {
        known += ", ...";
        break;
      }
      known += (known.empty() ? "" : ", ") + s->name;
    }
    *error =
        "unknown type '" + root_type + "'" +
        (known.empty() ? std::string(": no types known") : " (the schema defines " + known + ")");
    return false;
  }
  std::vector<Step> steps;
  if (!options.field.empty() && (!ParseFieldPath(options.field, &steps, error) ||
                                 !CheckFieldPath(*root, options.field, steps, error))) {
    return false;
  }
  if (size > 0 && data == nullptr) {
    *error = "no sample data";
    return false;
  }
  Decoder decoder(data, size, options, steps, out);
  if (!decoder.Run(*root)) {
    *error = decoder.error();
    return false;
  }
  return true;
}

}  // namespace magpie::cdr
