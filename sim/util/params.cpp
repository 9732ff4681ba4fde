#include "sim/util/params.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "sim/util/error.h"

namespace mpsfx {

using json = nlohmann::json;

bool Range::contains(double x) const {
  if (std::isnan(x)) return false;
  if (lo_open ? !(x > lo) : !(x >= lo)) return false;
  if (hi_open ? !(x < hi) : !(x <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return fmt::format("in {}{}, {}{}", lo_open ? "(" : "[", lo, hi, hi_open ? ")" : "]");
  if (has_lo) return fmt::format("{} {}", lo_open ? ">" : ">=", lo);
  if (has_hi) return fmt::format("{} {}", hi_open ? "<" : "<=", hi);
  return "a finite number";
}

static std::string escape_pointer_token(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

Params::Params(std::shared_ptr<const json> root, const json* node, std::string file, std::string pointer)
    : root_(std::move(root)), node_(node), file_(std::move(file)), pointer_(std::move(pointer)),
      used_(std::make_shared<std::set<std::string>>()) {}

namespace {

// "line L, column C" of a byte offset (1-based line and column).
std::string line_column(const std::string& text, std::size_t byte) {
  std::size_t line = 1, col = 1;
  for (std::size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
  }
  return fmt::format("line {}, column {}", line, col);
}

// Where the nesting of objects and arrays first exceeds `limit` (outside strings and comments), or npos. A scene
// nests a few levels; a file nested thousands deep is not a scene, and the JSON values the parser would build from
// it are destroyed recursively (100 000 levels overflowed the stack: a crash instead of an error).
std::size_t too_deep(const std::string& t, int limit) {
  int depth = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (c == '"') {  // a string: skip to its closing quote (escapes skip a character)
      for (++i; i < t.size() && t[i] != '"'; ++i)
        if (t[i] == '\\') ++i;
    } else if (c == '/' && i + 1 < t.size() && t[i + 1] == '/') {
      // nlohmann ends a line comment at \n, \r or \0 (lexer.hpp): so must this, or "//x\r" would hide deep arrays.
      while (i < t.size() && t[i] != '\n' && t[i] != '\r' && t[i] != '\0') ++i;
    } else if (c == '/' && i + 1 < t.size() && t[i + 1] == '*') {
      const auto end = t.find("*/", i + 2);
      i = end == std::string::npos ? t.size() : end + 1;
    } else if (c == '{' || c == '[') {
      if (++depth > limit) return i;
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return std::string::npos;
}

// JSON pointer of the key being parsed: the keys and array indices of the enclosing containers.
struct KeyTracker {
  struct Level {
    bool object = false;
    std::set<std::string> keys;
    std::string key;
    long index = -1;
  };
  std::vector<Level> levels;
  std::string pointer_to(const std::string& last) const {
    std::string out;
    for (std::size_t k = 0; k + 1 < levels.size(); ++k)
      out += "/" + (levels[k].object ? escape_pointer_token(levels[k].key) : std::to_string(levels[k].index));
    return out + "/" + escape_pointer_token(last);
  }
};

}  // namespace

Params Params::load_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path, "", "is a directory, not a scene file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "", "cannot open scene file");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, "", "cannot read scene file");
  if (ss.str().find_first_not_of(" \t\r\n") == std::string::npos) throw InputError(path, "", "the scene file is empty");
  json j = parse_json_text(ss.str(), path);
  if (!j.is_object()) throw InputError(path, "/", "a scene file must hold one JSON object");
  return from_json(std::move(j), path);
}

nlohmann::json parse_json_text(const std::string& text, const std::string& path) {
  constexpr int kMaxDepth = 64;
  if (const auto at = too_deep(text, kMaxDepth); at != std::string::npos)
    throw InputError(path, line_column(text, at), fmt::format("objects and arrays nested deeper than {} levels", kMaxDepth));
  json j;
  // A key given twice in one object: nlohmann keeps the last silently, so a scene's first value would be ignored
  // without a word. The parser's callback sees every key with the containers around it.
  KeyTracker keys;
  const json::parser_callback_t on_event = [&](int, json::parse_event_t ev, json& parsed) {
    using E = json::parse_event_t;
    auto& lv = keys.levels;
    switch (ev) {
      case E::object_start:
      case E::array_start:
        if (!lv.empty() && !lv.back().object) ++lv.back().index;
        lv.push_back({ev == E::object_start, {}, {}, -1});
        break;
      case E::object_end:
      case E::array_end:
        if (!lv.empty()) lv.pop_back();
        break;
      case E::key: {
        const std::string k = parsed.get<std::string>();
        if (!lv.back().keys.insert(k).second)
          throw InputError(path, keys.pointer_to(k), "key given twice in one object (which value is meant?)");
        lv.back().key = k;
        break;
      }
      case E::value:
        if (!lv.empty() && !lv.back().object) ++lv.back().index;
        break;
    }
    return true;
  };
  try {
    j = json::parse(text, on_event, true, /*ignore_comments=*/true);
  } catch (const json::parse_error& e) {
    // Turn the byte offset into line:column for the user, and keep the parser's reason without its own position
    // ("[json.exception.parse_error.101] parse error at line 1, column 5: syntax error while parsing ...").
    std::string what = e.what();
    if (const auto col = what.find(", column "); col != std::string::npos)
      if (const auto colon = what.find(": ", col); colon != std::string::npos) what = what.substr(colon + 2);
    // and without its echo of the text ("; last read: '...'"): the position says where.
    if (const auto echo = what.find("; last read: '"); echo != std::string::npos) {
      if (const auto end = what.find("'; ", echo + 14); end != std::string::npos) what.erase(echo, end + 1 - echo);
      else what.erase(echo);
    }
    throw InputError(path, line_column(text, e.byte > 0 ? e.byte - 1 : 0), "malformed JSON: " + what);
  } catch (const json::exception& e) {
    // Anything else the parser refuses (a number out of the double range, 1e999): its own words, without the
    // "[json.exception...]" prefix.
    std::string what = e.what();
    if (const auto close = what.find("] "); close != std::string::npos) what = what.substr(close + 2);
    throw InputError(path, "", "malformed JSON: " + what);
  }
  return j;
}

Params Params::from_json(json j, std::string file_label) {
  auto root = std::make_shared<const json>(std::move(j));
  const json* node = root.get();
  return Params(root, node, std::move(file_label), "");
}

std::string Params::path_of(std::string_view key) const { return pointer_ + "/" + escape_pointer_token(key); }

void Params::fail(std::string_view key, const std::string& reason) const {
  throw InputError(file_, key.empty() ? (pointer_.empty() ? "/" : pointer_) : path_of(key), reason);
}

bool Params::has(std::string_view key) const { return node_->is_object() && node_->contains(key); }

void Params::skip(std::string_view key) const { used_->insert(std::string(key)); }

const json* Params::get(std::string_view key) const {
  used_->insert(std::string(key));
  if (!node_->is_object()) return nullptr;
  auto it = node_->find(key);
  return it == node_->end() ? nullptr : &*it;
}

double Params::checked_number(std::string_view key, const json& v, Range r) const {
  if (!v.is_number()) fail(key, fmt::format("expected a number, got {}", v.type_name()));
  const double x = v.get<double>();
  if (!std::isfinite(x)) fail(key, "must be finite");
  if (!r.contains(x)) fail(key, fmt::format("must be {}, got {}", r.describe(), x));
  return x;
}

double Params::number(std::string_view key, double def, Range r) const {
  const json* v = get(key);
  return v ? checked_number(key, *v, r) : def;
}

double Params::number(std::string_view key, Range r) const {
  const json* v = get(key);
  if (!v) fail(key, "required number is missing");
  return checked_number(key, *v, r);
}

int Params::integer(std::string_view key, int def, Range r) const {
  return has(key) ? integer(key, r) : (skip(key), def);
}

int Params::integer(std::string_view key, Range r) const {
  const json* v = get(key);
  if (!v) fail(key, "required integer is missing");
  // 2.0 is a whole number too; 2.5 is not.
  if (!v->is_number() || (v->is_number_float() && std::trunc(v->get<double>()) != v->get<double>()))
    fail(key, fmt::format("expected an integer, got {}", v->is_number() ? "a fractional number" : v->type_name()));
  const double x = v->get<double>();
  if (!r.contains(x)) fail(key, fmt::format("must be {}, got {}", r.describe(), x));
  if (x > std::numeric_limits<int>::max() || x < std::numeric_limits<int>::min()) fail(key, "integer out of range");
  return static_cast<int>(x);
}

bool Params::boolean(std::string_view key, bool def) const {
  const json* v = get(key);
  if (!v) return def;
  if (!v->is_boolean()) fail(key, fmt::format("expected true or false, got {}", v->type_name()));
  return v->get<bool>();
}

std::string Params::string(std::string_view key, std::string def) const {
  return has(key) ? string(key) : (skip(key), def);
}

std::string Params::string(std::string_view key) const {
  const json* v = get(key);
  if (!v) fail(key, "required string is missing");
  if (!v->is_string()) fail(key, fmt::format("expected a string, got {}", v->type_name()));
  return v->get<std::string>();
}

static std::string join_quoted(const std::vector<std::string>& xs) {
  std::string out;
  for (std::size_t i = 0; i < xs.size(); ++i) out += (i ? ", \"" : "\"") + xs[i] + "\"";
  return out;
}

std::string Params::choice(std::string_view key, std::string def, const std::vector<std::string>& allowed) const {
  return has(key) ? choice(key, allowed) : (skip(key), def);
}

std::string Params::choice(std::string_view key, const std::vector<std::string>& allowed) const {
  const std::string s = string(key);
  for (const auto& a : allowed)
    if (a == s) return s;
  fail(key, fmt::format("unknown choice \"{}\"; expected one of {}", s, join_quoted(allowed)));
}

std::vector<double> Params::numbers(std::string_view key, std::size_t n, Range r) const {
  const json* v = get(key);
  if (!v) fail(key, fmt::format("required array of {} numbers is missing", n));
  if (!v->is_array()) fail(key, fmt::format("expected an array of {} numbers, got {}", n, v->type_name()));
  if (n != 0 && v->size() != n) fail(key, fmt::format("expected {} numbers, got {}", n, v->size()));
  std::vector<double> out;
  for (std::size_t i = 0; i < v->size(); ++i) {
    const json& e = (*v)[i];
    const std::string k = std::string(key) + "/" + std::to_string(i);
    if (!e.is_number()) throw InputError(file_, path_of(key) + "/" + std::to_string(i), "expected a number");
    const double x = e.get<double>();
    if (!std::isfinite(x) || !r.contains(x))
      throw InputError(file_, path_of(key) + "/" + std::to_string(i), fmt::format("must be {}, got {}", r.describe(), x));
    out.push_back(x);
  }
  return out;
}

std::vector<double> Params::numbers(std::string_view key, std::vector<double> def, Range r) const {
  return has(key) ? numbers(key, def.size(), r) : (skip(key), def);
}

Params Params::child(std::string_view key) const {
  const json* v = get(key);
  if (!v) fail(key, "required object is missing");
  if (!v->is_object()) fail(key, fmt::format("expected an object, got {}", v->type_name()));
  return Params(root_, v, file_, path_of(key));
}

Params Params::child_or_empty(std::string_view key) const {
  if (has(key)) return child(key);
  skip(key);
  static const json empty = json::object();
  return Params(root_, &empty, file_, path_of(key));
}

std::vector<Params> Params::objects(std::string_view key) const {
  const json* v = get(key);
  std::vector<Params> out;
  if (!v) return out;
  if (!v->is_array()) fail(key, fmt::format("expected an array of objects, got {}", v->type_name()));
  for (std::size_t i = 0; i < v->size(); ++i) {
    const std::string p = path_of(key) + "/" + std::to_string(i);
    if (!(*v)[i].is_object()) throw InputError(file_, p, "expected an object");
    out.push_back(Params(root_, &(*v)[i], file_, p));
  }
  return out;
}

std::vector<std::string> Params::keys() const {
  std::vector<std::string> out;
  if (node_->is_object())
    for (auto it = node_->begin(); it != node_->end(); ++it) out.push_back(it.key());
  return out;
}

void Params::finish() const {
  if (!node_->is_object()) return;
  for (auto it = node_->begin(); it != node_->end(); ++it)
    if (!used_->count(it.key())) fail(it.key(), "unknown key (misspelt, or not used by this scene type)");
}

}  // namespace mpsfx
