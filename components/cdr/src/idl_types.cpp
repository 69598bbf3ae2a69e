// IDL subset parser: tokenizer, recursive descent, name resolution.
#include "magpie/cdr/idl_types.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "cdr_internal.hpp"

namespace magpie::cdr {

using namespace internal;

namespace {

constexpr int kMaxSchemaNesting = 100;  // modules, sequence<sequence<...>>, typedef chains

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

}  // namespace magpie::cdr
