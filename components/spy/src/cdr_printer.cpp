// IDL subset parser (tokenizer, recursive descent, name resolution) and the CDR walker that
// prints a sample while it checks every read against the sample's end.
#include "magpie/spy/cdr_printer.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

namespace magpie::spy {

using Kind = Type::Kind;

namespace {

constexpr int kMaxSchemaNesting = 100;  // modules, sequence<sequence<...>>, typedef chains
constexpr int kMaxSampleNesting = 100;  // structs within structs while decoding
constexpr uint64_t kMaxArrayElements = uint64_t{1} << 32;
constexpr uint64_t kSizeCap = uint64_t{1} << 62;  // saturation of minimum wire sizes

bool IsPrimitive(Kind k) { return k <= Kind::kDouble || k == Kind::kEnum; }

size_t PrimitiveSize(Kind k) {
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

const char* PrimitiveName(Kind k) {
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
bool IsInline(const Type& t) {
  if (t.kind == Kind::kSequence || t.kind == Kind::kArray) return IsInline(*t.element);
  return t.kind != Kind::kStruct;
}

std::string Join(const std::string& scope, const std::string& name) {
  return scope.empty() ? name : scope + "::" + name;
}

std::string ScopeOf(const std::string& scoped) {
  const size_t p = scoped.rfind("::");
  return p == std::string::npos ? std::string() : scoped.substr(0, p);
}

// Where IDL looks for `written` used inside `scope`: the scope, then each enclosing one.
std::vector<std::string> Candidates(const std::string& written, const std::string& scope) {
  if (written.rfind("::", 0) == 0) return {written.substr(2)};
  std::vector<std::string> out;
  std::string s = scope;
  while (true) {
    out.push_back(Join(s, written));
    if (s.empty()) break;
    s = ScopeOf(s);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Tokenizer.

struct Token {
  enum class K { kEnd, kIdent, kNumber, kString, kChar, kPunct };
  K kind = K::kEnd;
  std::string text;
  int line = 0;
};

bool IsIdentStart(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}
bool IsDigit(char c) { return c >= '0' && c <= '9'; }
bool IsIdentChar(char c) { return IsIdentStart(c) || IsDigit(c); }

struct Section {
  int first_line;
  std::string name;
};

class Tokenizer {
 public:
  explicit Tokenizer(const std::string& text) : text_(text) {}

  bool Run(std::vector<Token>* tokens, std::vector<Section>* sections, std::string* error) {
    size_t i = 0;
    const size_t n = text_.size();
    bool line_start = true;
    while (i < n) {
      if (line_start) {
        line_start = false;
        // Preprocessor lines, ros2idl separators ("=====") and "IDL: pkg/msg/Type" lines.
        size_t j = i;
        while (j < n && (text_[j] == ' ' || text_[j] == '\t')) ++j;
        size_t eol = text_.find('\n', j);
        if (eol == std::string::npos) eol = n;
        std::string line = text_.substr(j, eol - j);
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        const bool separator =
            line.size() >= 3 && line.find_first_not_of('=') == std::string::npos;
        if (line.rfind("IDL:", 0) == 0) {
          std::string name = line.substr(4);
          name.erase(0, name.find_first_not_of(' '));
          sections->push_back({line_, name});
        }
        if (separator || line.rfind("IDL:", 0) == 0 || line.rfind("#", 0) == 0) {
          i = eol;
          continue;
        }
      }
      const char c = text_[i];
      if (c == '\n') {
        ++line_;
        line_start = true;
        ++i;
        continue;
      }
      if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++i;
        continue;
      }
      if (c == '/' && i + 1 < n && text_[i + 1] == '/') {
        while (i < n && text_[i] != '\n') ++i;
        continue;
      }
      if (c == '/' && i + 1 < n && text_[i + 1] == '*') {
        const int start_line = line_;
        i += 2;
        while (i + 1 < n && !(text_[i] == '*' && text_[i + 1] == '/')) {
          if (text_[i] == '\n') ++line_;
          ++i;
        }
        if (i + 1 >= n) {
          *error = Where(start_line, *sections) + "unterminated /* comment";
          return false;
        }
        i += 2;
        continue;
      }
      Token t;
      t.line = line_;
      if (IsIdentStart(c)) {
        size_t j = i;
        while (j < n && IsIdentChar(text_[j])) ++j;
        t.kind = Token::K::kIdent;
        t.text = text_.substr(i, j - i);
        i = j;
      } else if (IsDigit(c) || (c == '.' && i + 1 < n && IsDigit(text_[i + 1]))) {
        size_t j = i;
        const bool hex = c == '0' && i + 1 < n && (text_[i + 1] == 'x' || text_[i + 1] == 'X');
        while (j < n) {
          const char d = text_[j];
          if (IsIdentChar(d) || d == '.') {
            ++j;
          } else if ((d == '+' || d == '-') && !hex &&
                     (text_[j - 1] == 'e' || text_[j - 1] == 'E')) {
            ++j;
          } else {
            break;
          }
        }
        t.kind = Token::K::kNumber;
        t.text = text_.substr(i, j - i);
        i = j;
      } else if (c == '"' || c == '\'') {
        size_t j = i + 1;
        while (j < n && text_[j] != c && text_[j] != '\n') j += text_[j] == '\\' ? 2 : 1;
        if (j >= n || text_[j] != c) {
          *error = Where(line_, *sections) + "unterminated " +
                   (c == '"' ? "string" : "character") + " literal";
          return false;
        }
        t.kind = c == '"' ? Token::K::kString : Token::K::kChar;
        t.text = text_.substr(i, j + 1 - i);
        i = j + 1;
      } else if (c == ':' && i + 1 < n && text_[i + 1] == ':') {
        t.kind = Token::K::kPunct;
        t.text = "::";
        i += 2;
      } else if (std::strchr("{}()<>[];,=@:-+*/%~|&^", c) != nullptr) {
        t.kind = Token::K::kPunct;
        t.text = std::string(1, c);
        ++i;
      } else {
        char buf[8];
        std::snprintf(buf, sizeof buf, "0x%02x", static_cast<unsigned char>(c));
        *error = Where(line_, *sections) + "unexpected character " +
                 (c > 0x20 && c < 0x7f ? "'" + std::string(1, c) + "'" : std::string(buf));
        return false;
      }
      tokens->push_back(std::move(t));
    }
    Token end;
    end.line = line_;
    tokens->push_back(end);
    return true;
  }

  static std::string Where(int line, const std::vector<Section>& sections) {
    const Section* s = nullptr;
    for (const auto& sec : sections) {
      if (sec.first_line <= line) s = &sec;
    }
    return "schema line " + std::to_string(line) + (s ? " (" + s->name + ")" : "") + ": ";
  }

 private:
  const std::string& text_;
  int line_ = 1;
};

bool ParseInteger(const std::string& text, uint64_t* value) {
  int base = 10;
  size_t start = 0;
  if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    base = 16;
    start = 2;
  } else if (text.size() > 1 && text[0] == '0') {
    base = 8;
    start = 1;
  }
  const char* first = text.data() + start;
  const char* last = text.data() + text.size();
  const auto r = std::from_chars(first, last, *value, base);
  return r.ec == std::errc() && r.ptr == last;
}

bool IsReserved(const std::string& w) {
  static const char* const kWords[] = {
      "module", "struct", "const", "typedef", "enum", "union", "sequence", "string", "wstring",
      "boolean", "octet", "char", "wchar", "short", "long", "unsigned", "float", "double",
      "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "fixed", "any",
      "map", "bitmask", "bitset", "interface", "exception", "valuetype", "native", "switch",
      "case", "default", "TRUE", "FALSE"};
  for (const char* k : kWords) {
    if (w == k) return true;
  }
  return false;
}

std::string FormatUnsigned(uint64_t v) { return std::to_string(v); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// Parser: builds the definitions of one text apart, resolves them against those already known
// and commits them only when the whole text is good.

class IdlParser {
 public:
  explicit IdlParser(IdlTypes* types) : types_(types) {}

  bool Parse(const std::string& text, std::string* error) {
    Tokenizer tokenizer(text);
    if (!tokenizer.Run(&tokens_, &sections_, error)) return false;
    if (!ParseDefinitions("", false, 0) || !ResolveAll() || !CheckCycles()) {
      *error = error_;
      return false;
    }
    if (structs_seen_ == 0) {
      *error = "the schema defines no struct";
      return false;
    }
    for (auto& [name, s] : structs_) types_->structs_.emplace(name, std::move(s));
    types_->order_.insert(types_->order_.end(), order_.begin(), order_.end());
    for (auto& [name, e] : enums_) types_->enums_.emplace(name, std::move(e));
    for (auto& [name, t] : typedefs_) types_->typedefs_.emplace(name, std::move(t));
    for (auto& [name, v] : consts_) types_->int_consts_.emplace(name, v);
    return true;
  }

 private:
  using TypePtr = std::shared_ptr<const Type>;

  // --- tokens

  const Token& Peek() const { return tokens_[pos_]; }
  const Token& Next() {
    const Token& t = tokens_[pos_];
    if (pos_ + 1 < tokens_.size()) ++pos_;
    return t;
  }
  bool IsPunct(const Token& t, const char* p) const {
    return t.kind == Token::K::kPunct && t.text == p;
  }
  bool PeekPunct(const char* p) const { return IsPunct(Peek(), p); }
  static std::string Describe(const Token& t) {
    return t.kind == Token::K::kEnd ? "the end of the schema" : "'" + t.text + "'";
  }
  bool Fail(const Token& t, const std::string& message) {
    error_ = Tokenizer::Where(t.line, sections_) + message;
    return false;
  }
  bool Expect(const char* p, const std::string& context) {
    const Token& t = Next();
    if (IsPunct(t, p)) return true;
    return Fail(t, std::string("expected '") + p + "' " + context + ", got " + Describe(t));
  }
  bool ExpectIdent(const std::string& what, std::string* out) {
    const Token& t = Next();
    if (t.kind != Token::K::kIdent || IsReserved(t.text)) {
      return Fail(t, "expected " + what + ", got " + Describe(t));
    }
    *out = t.text;
    return true;
  }
  bool ScopedName(std::string* out) {  // after the first token was checked to be one
    std::string name;
    if (PeekPunct("::")) {
      Next();
      name = "::";
    }
    std::string part;
    if (!ExpectIdent("a name", &part)) return false;
    name += part;
    while (PeekPunct("::")) {
      Next();
      if (!ExpectIdent("a name after '::'", &part)) return false;
      name += "::" + part;
    }
    *out = name;
    return true;
  }

  // --- lookups over this text's definitions and those already committed

  const Struct* FindStruct(const std::string& n) const {
    auto it = structs_.find(n);
    if (it != structs_.end()) return it->second.get();
    auto jt = types_->structs_.find(n);
    return jt != types_->structs_.end() ? jt->second.get() : nullptr;
  }
  const Enum* FindEnum(const std::string& n) const {
    auto it = enums_.find(n);
    if (it != enums_.end()) return it->second.get();
    auto jt = types_->enums_.find(n);
    return jt != types_->enums_.end() ? jt->second.get() : nullptr;
  }
  IdlTypes::Typedef* FindTypedef(const std::string& n) {
    auto it = typedefs_.find(n);
    if (it != typedefs_.end()) return &it->second;
    auto jt = types_->typedefs_.find(n);
    return jt != types_->typedefs_.end() ? &jt->second : nullptr;
  }
  const int64_t* FindConst(const std::string& n) const {
    auto it = consts_.find(n);
    if (it != consts_.end()) return &it->second;
    auto jt = types_->int_consts_.find(n);
    return jt != types_->int_consts_.end() ? &jt->second : nullptr;
  }
  bool Defined(const std::string& n) const {
    return FindStruct(n) || FindEnum(n) || typedefs_.count(n) || types_->typedefs_.count(n);
  }

  // --- grammar

  bool SkipAnnotations(bool* key) {
    while (PeekPunct("@")) {
      const Token& at = Next();
      // Annotation names may be keywords (@default).
      std::string name;
      while (true) {
        if (PeekPunct("::")) name += Next().text;
        if (Peek().kind != Token::K::kIdent) {
          return Fail(at, "expected an annotation name after '@', got " + Describe(Peek()));
        }
        name += Next().text;
        if (!PeekPunct("::")) break;
      }
      bool is_key = name == "key" || name == "Key";
      if (PeekPunct("(")) {
        const Token& open = Next();
        int depth = 1;
        std::vector<std::string> args;
        while (depth > 0) {
          const Token& t = Next();
          if (t.kind == Token::K::kEnd) return Fail(open, "unclosed '(' of annotation @" + name);
          if (IsPunct(t, "(")) ++depth;
          if (IsPunct(t, ")")) --depth;
          if (depth > 0) args.push_back(t.text);
        }
        if (args.size() == 1 && (args[0] == "FALSE" || args[0] == "false")) is_key = false;
      }
      if (is_key && key) *key = true;
    }
    return true;
  }

  bool ParseDefinitions(const std::string& scope, bool in_module, int depth) {
    if (depth > kMaxSchemaNesting) return Fail(Peek(), "modules nested too deeply");
    while (true) {
      const Token& t = Peek();
      if (t.kind == Token::K::kEnd) {
        if (in_module) {
          return Fail(t, "expected '}' closing module " + scope + ", got " + Describe(t));
        }
        return true;
      }
      if (in_module && IsPunct(t, "}")) return true;
      if (IsPunct(t, ";")) {
        Next();
        continue;
      }
      if (!SkipAnnotations(nullptr)) return false;
      const Token& kw = Next();
      if (kw.kind == Token::K::kIdent && kw.text == "module") {
        std::string name;
        if (!ExpectIdent("a module name", &name)) return false;
        if (!Expect("{", "after module " + name)) return false;
        if (!ParseDefinitions(Join(scope, name), true, depth + 1)) return false;
        if (!Expect("}", "closing module " + Join(scope, name))) return false;
      } else if (kw.kind == Token::K::kIdent && kw.text == "struct") {
        if (!ParseStruct(scope)) return false;
      } else if (kw.kind == Token::K::kIdent && kw.text == "const") {
        if (!ParseConst(scope)) return false;
      } else if (kw.kind == Token::K::kIdent && kw.text == "typedef") {
        if (!ParseTypedef(scope)) return false;
      } else if (kw.kind == Token::K::kIdent && kw.text == "enum") {
        if (!ParseEnum(scope)) return false;
      } else if (kw.kind == Token::K::kIdent &&
                 (kw.text == "union" || kw.text == "bitmask" || kw.text == "bitset" ||
                  kw.text == "exception" || kw.text == "interface" || kw.text == "valuetype" ||
                  kw.text == "native" || kw.text == "abstract" || kw.text == "local" ||
                  kw.text == "eventtype" || kw.text == "component" || kw.text == "import")) {
        return Fail(kw, "unsupported IDL construct '" + kw.text + "'");
      } else {
        return Fail(kw, "expected a definition (module, struct, const, typedef, enum), got " +
                            Describe(kw));
      }
    }
  }

  bool ParseStruct(const std::string& scope) {
    std::string name;
    if (!ExpectIdent("a struct name", &name)) return false;
    if (PeekPunct(";")) {  // forward declaration
      Next();
      return true;
    }
    if (PeekPunct(":")) {
      return Fail(Peek(), "struct inheritance (struct " + name + " : ...) is not supported");
    }
    if (!Expect("{", "after struct " + name)) return false;
    auto s = std::make_unique<Struct>();
    s->name = Join(scope, name);
    while (!PeekPunct("}")) {
      if (Peek().kind == Token::K::kEnd) {
        return Fail(Peek(),
                    "expected '}' closing struct " + s->name + ", got the end of the schema");
      }
      bool key = false;
      if (!SkipAnnotations(&key)) return false;
      TypePtr type;
      if (!ParseType(scope, &type, 0)) return false;
      while (true) {
        const Token& at = Peek();
        std::string field;
        if (!ExpectIdent("a field name", &field)) return false;
        TypePtr full;
        if (!ParseArrayDims(scope, type, &full)) return false;
        for (const Field& f : s->fields) {
          if (f.name == field) {
            return Fail(at, "field " + field + " defined twice in struct " + s->name);
          }
        }
        s->fields.push_back(Field{field, full, key});
        if (!PeekPunct(",")) break;
        Next();
      }
      if (!Expect(";", "after field " + s->fields.back().name)) return false;
    }
    Next();  // '}'
    if (!Expect(";", "after struct " + s->name)) return false;
    ++structs_seen_;
    if (Defined(s->name)) return true;  // the first definition wins
    scopes_[s->name] = scope;
    order_.push_back(s.get());
    structs_.emplace(s->name, std::move(s));
    return true;
  }

  bool ParseConst(const std::string& scope) {
    TypePtr type;
    if (!ParseType(scope, &type, 0)) return false;
    std::string name;
    if (!ExpectIdent("a constant name", &name)) return false;
    if (!Expect("=", "after constant " + name)) return false;
    std::vector<Token> value;
    while (!PeekPunct(";")) {
      if (Peek().kind == Token::K::kEnd) return Fail(Peek(), "expected ';' after constant " + name);
      value.push_back(Next());
    }
    Next();
    if (value.empty()) return Fail(Peek(), "constant " + name + " has no value");
    // Integer constants (usable as bounds): a literal, a negated one, or another constant.
    uint64_t u = 0;
    const std::string full = Join(scope, name);
    if (value.size() == 1 && value[0].kind == Token::K::kNumber &&
        ParseInteger(value[0].text, &u) &&
        u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      consts_.emplace(full, static_cast<int64_t>(u));
    } else if (value.size() == 2 && IsPunct(value[0], "-") && value[1].kind == Token::K::kNumber &&
               ParseInteger(value[1].text, &u) &&
               u <= static_cast<uint64_t>(std::numeric_limits<int64_t>::max())) {
      consts_.emplace(full, -static_cast<int64_t>(u));
    } else if (value.size() == 1 && value[0].kind == Token::K::kIdent) {
      for (const auto& c : Candidates(value[0].text, scope)) {
        if (const int64_t* v = FindConst(c)) {
          consts_.emplace(full, *v);
          break;
        }
      }
    }
    return true;
  }

  bool ParseTypedef(const std::string& scope) {
    TypePtr type;
    if (!ParseType(scope, &type, 0)) return false;
    while (true) {
      std::string name;
      if (!ExpectIdent("a typedef name", &name)) return false;
      TypePtr full;
      if (!ParseArrayDims(scope, type, &full)) return false;
      const std::string scoped = Join(scope, name);
      if (!Defined(scoped)) typedefs_.emplace(scoped, IdlTypes::Typedef{full, scope});
      if (!PeekPunct(",")) break;
      Next();
    }
    return Expect(";", "after typedef");
  }

  bool ParseEnum(const std::string& scope) {
    std::string name;
    if (!ExpectIdent("an enum name", &name)) return false;
    if (!Expect("{", "after enum " + name)) return false;
    auto e = std::make_unique<Enum>();
    e->name = Join(scope, name);
    while (true) {
      if (!SkipAnnotations(nullptr)) return false;
      std::string value;
      if (!ExpectIdent("an enumerator of " + e->name, &value)) return false;
      e->enumerators.push_back(value);
      if (!PeekPunct(",")) break;
      Next();
    }
    if (!Expect("}", "closing enum " + e->name)) return false;
    if (!Expect(";", "after enum " + e->name)) return false;
    if (!Defined(e->name)) enums_.emplace(e->name, std::move(e));
    return true;
  }

  // A positive integer: a literal or an integer constant.
  bool ParseBound(const std::string& scope, uint64_t* bound) {
    const Token& t = Next();
    if (t.kind == Token::K::kNumber) {
      if (!ParseInteger(t.text, bound) || *bound == 0) {
        return Fail(t, "expected a positive integer, got " + Describe(t));
      }
      return true;
    }
    if (t.kind == Token::K::kIdent || IsPunct(t, "::")) {
      --pos_;
      std::string name;
      if (!ScopedName(&name)) return false;
      for (const auto& c : Candidates(name, scope)) {
        if (const int64_t* v = FindConst(c)) {
          if (*v <= 0) return Fail(t, "constant " + name + " is not a positive integer");
          *bound = static_cast<uint64_t>(*v);
          return true;
        }
      }
      return Fail(t, "unknown integer constant '" + name + "'");
    }
    return Fail(t, "expected a positive integer, got " + Describe(t));
  }

  bool ParseArrayDims(const std::string& scope, const TypePtr& element, TypePtr* out) {
    std::vector<uint64_t> dims;
    uint64_t total = 1;
    while (PeekPunct("[")) {
      const Token& open = Next();
      uint64_t n = 0;
      if (!ParseBound(scope, &n)) return false;
      if (!Expect("]", "closing the array size")) return false;
      if (n > kMaxArrayElements || total * n > kMaxArrayElements) {
        return Fail(open, "array too large");
      }
      total *= n;
      dims.push_back(n);
    }
    TypePtr t = element;
    for (auto it = dims.rbegin(); it != dims.rend(); ++it) {
      auto a = std::make_shared<Type>();
      a->kind = Kind::kArray;
      a->bound = *it;
      a->element = t;
      t = a;
    }
    *out = t;
    return true;
  }

  bool ParseType(const std::string& scope, TypePtr* out, int depth) {
    if (depth > kMaxSchemaNesting) return Fail(Peek(), "types nested too deeply");
    const Token& t = Peek();
    auto type = std::make_shared<Type>();
    if (IsPunct(t, "::")) {
      type->kind = Kind::kName;
      if (!ScopedName(&type->name)) return false;
      *out = type;
      return true;
    }
    if (t.kind != Token::K::kIdent) return Fail(t, "expected a type, got " + Describe(t));
    Next();
    static const std::pair<const char*, Kind> kSimple[] = {
        {"boolean", Kind::kBool},   {"octet", Kind::kOctet},   {"char", Kind::kChar},
        {"int8", Kind::kInt8},      {"uint8", Kind::kUint8},   {"int16", Kind::kInt16},
        {"uint16", Kind::kUint16},  {"int32", Kind::kInt32},   {"uint32", Kind::kUint32},
        {"int64", Kind::kInt64},    {"uint64", Kind::kUint64}, {"float", Kind::kFloat},
        {"double", Kind::kDouble},  {"short", Kind::kInt16}};
    for (const auto& [word, kind] : kSimple) {
      if (t.text == word) {
        type->kind = kind;
        *out = type;
        return true;
      }
    }
    const std::string& w = t.text;
    if (w == "long") {
      type->kind = Kind::kInt32;
      if (Peek().kind == Token::K::kIdent && Peek().text == "long") {
        Next();
        type->kind = Kind::kInt64;
      } else if (Peek().kind == Token::K::kIdent && Peek().text == "double") {
        return Fail(t, "unsupported type 'long double'");
      }
    } else if (w == "unsigned") {
      const Token& u = Next();
      if (u.kind == Token::K::kIdent && u.text == "short") {
        type->kind = Kind::kUint16;
      } else if (u.kind == Token::K::kIdent && u.text == "long") {
        type->kind = Kind::kUint32;
        if (Peek().kind == Token::K::kIdent && Peek().text == "long") {
          Next();
          type->kind = Kind::kUint64;
        }
      } else {
        return Fail(u, "expected 'short' or 'long' after 'unsigned', got " + Describe(u));
      }
    } else if (w == "string") {
      type->kind = Kind::kString;
      if (PeekPunct("<")) {
        Next();
        if (!ParseBound(scope, &type->bound)) return false;
        if (!Expect(">", "closing string<")) return false;
      }
    } else if (w == "sequence") {
      type->kind = Kind::kSequence;
      if (!Expect("<", "after sequence")) return false;
      TypePtr element;
      if (!ParseType(scope, &element, depth + 1)) return false;
      type->element = element;
      if (PeekPunct(",")) {
        Next();
        if (!ParseBound(scope, &type->bound)) return false;
      }
      if (!Expect(">", "closing sequence<")) return false;
    } else if (w == "wstring" || w == "wchar" || w == "fixed" || w == "any" || w == "map" ||
               w == "Object" || w == "ValueBase") {
      return Fail(t, "unsupported type '" + w + "'");
    } else if (IsReserved(w)) {
      return Fail(t, "expected a type, got " + Describe(t));
    } else {
      --pos_;
      type->kind = Kind::kName;
      if (!ScopedName(&type->name)) return false;
    }
    *out = type;
    return true;
  }

  // --- names to definitions

  bool Resolve(TypePtr* t, const std::string& scope, const std::string& where, int depth) {
    if (depth > kMaxSchemaNesting) {
      error_ = "typedefs nested too deeply (a typedef loop?) at " + where;
      return false;
    }
    const Type& cur = **t;
    if (cur.kind == Kind::kSequence || cur.kind == Kind::kArray) {
      TypePtr element = cur.element;
      if (!Resolve(&element, scope, where, depth + 1)) return false;
      if (element != cur.element) {
        auto copy = std::make_shared<Type>(cur);
        copy->element = element;
        *t = copy;
      }
      return true;
    }
    if (cur.kind != Kind::kName) return true;
    for (const auto& c : Candidates(cur.name, scope)) {
      if (const Struct* s = FindStruct(c)) {
        auto r = std::make_shared<Type>();
        r->kind = Kind::kStruct;
        r->name = c;
        r->struct_def = s;
        *t = r;
        return true;
      }
      if (const Enum* e = FindEnum(c)) {
        auto r = std::make_shared<Type>();
        r->kind = Kind::kEnum;
        r->name = c;
        r->enum_def = e;
        *t = r;
        return true;
      }
      if (IdlTypes::Typedef* td = FindTypedef(c)) {
        TypePtr target = td->type;
        const std::string td_scope = td->scope;
        if (!Resolve(&target, td_scope, where, depth + 1)) return false;
        *t = target;
        return true;
      }
    }
    error_ = "unknown type '" + cur.name + "' of " + where;
    return false;
  }

  bool ResolveAll() {
    for (auto& [name, s] : structs_) {
      for (Field& f : s->fields) {
        if (!Resolve(&f.type, scopes_[name], "field " + name + "." + f.name, 0)) return false;
      }
    }
    return true;
  }

  // A struct may not contain itself other than through a sequence (it would never end).
  bool CheckCycles() {
    std::map<const Struct*, int> state;  // 1: being visited, 2: done
    for (const Struct* s : order_) {
      if (!Visit(s, &state)) return false;
    }
    return true;
  }
  bool Visit(const Struct* s, std::map<const Struct*, int>* state) {
    int& st = (*state)[s];
    if (st == 2) return true;
    st = 1;
    for (const Field& f : s->fields) {
      const Type* t = f.type.get();
      while (t->kind == Kind::kArray) t = t->element.get();
      if (t->kind != Kind::kStruct) continue;
      if ((*state)[t->struct_def] == 1) {
        error_ = "struct " + t->struct_def->name + " contains itself (field " + s->name + "." +
                 f.name + "); only a sequence may refer back to it";
        return false;
      }
      if (!Visit(t->struct_def, state)) return false;
    }
    (*state)[s] = 2;
    return true;
  }

  IdlTypes* types_;
  std::vector<Token> tokens_;
  std::vector<Section> sections_;
  size_t pos_ = 0;
  std::string error_;
  int structs_seen_ = 0;

  std::map<std::string, std::unique_ptr<Struct>> structs_;
  std::map<std::string, std::string> scopes_;
  std::vector<const Struct*> order_;
  std::map<std::string, std::unique_ptr<Enum>> enums_;
  std::map<std::string, IdlTypes::Typedef> typedefs_;
  std::map<std::string, int64_t> consts_;
};

std::string TypeToString(const Type& type) {
  switch (type.kind) {
    case Kind::kString:
      return type.bound ? "string<" + FormatUnsigned(type.bound) + ">" : "string";
    case Kind::kSequence:
      return "sequence<" + TypeToString(*type.element) +
             (type.bound ? ", " + FormatUnsigned(type.bound) : "") + ">";
    case Kind::kArray: {
      std::string dims;
      const Type* t = &type;
      while (t->kind == Kind::kArray) {
        dims += "[" + FormatUnsigned(t->bound) + "]";
        t = t->element.get();
      }
      return TypeToString(*t) + dims;
    }
    case Kind::kStruct:
    case Kind::kEnum:
    case Kind::kName:
      return type.name;
    default:
      return PrimitiveName(type.kind);
  }
}

bool IdlTypes::Parse(const std::string& ros2idl, std::string* error) {
  IdlParser parser(this);
  return parser.Parse(ros2idl, error);
}

const Struct* IdlTypes::Find(const std::string& name) const {
  std::string n = name;
  if (n.rfind("::", 0) == 0) n.erase(0, 2);
  for (size_t p = n.find('/'); p != std::string::npos; p = n.find('/', p + 2))
    n.replace(p, 1, "::");
  const size_t dds = n.find("::dds_::");
  if (dds != std::string::npos) {
    n.erase(dds, 6);  // "::dds_::Type_" -> "::Type_"
    if (!n.empty() && n.back() == '_') n.pop_back();
  }
  auto it = structs_.find(n);
  return it == structs_.end() ? nullptr : it->second.get();
}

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

}  // namespace magpie::spy
