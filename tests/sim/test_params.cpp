#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <utility>

#include "sim/util/error.h"
#include "sim/util/params.h"

using namespace mpsfx;

static Params P(const char* text) { return Params::from_json(nlohmann::json::parse(text), "scene.json"); }

TEST(Params, ReadsTypedValuesWithDefaults) {
  auto p = P(R"({"a": 2.5, "n": 3, "flag": true, "name": "x", "v": [1, 2, 3]})");
  EXPECT_DOUBLE_EQ(p.number("a", Range::positive()), 2.5);
  EXPECT_EQ(p.integer("n", 0), 3);
  EXPECT_TRUE(p.boolean("flag", false));
  EXPECT_EQ(p.string("name"), "x");
  EXPECT_EQ(p.vec<3>("v")[2], 3.0);
  EXPECT_DOUBLE_EQ(p.number("missing", 7.0), 7.0);
  EXPECT_NO_THROW(p.finish());
}

TEST(Params, UnknownKeyNamesFileAndPath) {
  auto p = P(R"({"materials": {"water": {"density": 1000, "viscosty": 1e-3}}})");
  auto w = p.child("materials").child("water");
  w.number("density");
  try {
    w.finish();
    FAIL() << "unknown key accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "scene.json");
    EXPECT_EQ(e.where(), "/materials/water/viscosty");
    EXPECT_NE(std::string(e.what()).find("unknown key"), std::string::npos);
  }
}

TEST(Params, RangeTypeAndChoiceErrors) {
  auto p = P(R"({"d": -1, "s": 5, "c": "fast", "i": 1.5, "v": [1, 2]})");
  EXPECT_THROW(p.number("d", Range::positive()), InputError);
  EXPECT_THROW(p.string("s"), InputError);
  EXPECT_THROW(p.choice("c", {"iccg", "cholmod"}), InputError);
  EXPECT_THROW(p.integer("i"), InputError);
  EXPECT_THROW(p.vec<3>("v"), InputError);
  EXPECT_THROW(p.number("absent"), InputError);
  try {
    p.choice("c", {"iccg", "cholmod"});
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"iccg\", \"cholmod\""), std::string::npos);
  }
}

// Writes `text` to `path`, loads it, and returns the InputError it must raise (file and message).
static std::pair<std::string, std::string> load_error(const char* path, const char* text) {
  { FILE* f = std::fopen(path, "w"); std::fputs(text, f); std::fclose(f); }
  std::pair<std::string, std::string> out{"", "(no error)"};
  try {
    Params::load_file(path);
  } catch (const InputError& e) {
    out = {e.file(), e.what()};
  }
  std::remove(path);
  return out;
}

TEST(Params, MalformedFileReportsLineAndReason) {
  const auto [file, what] = load_error("params_bad.json", "{\n  \"a\": 1,\n  \"b\": ]\n}\n");
  EXPECT_NE(what.find("line 3"), std::string::npos) << what;
  // The parser's own reason, without its position (given once, as line:column) or its echo of the text.
  EXPECT_NE(what.find("malformed JSON: syntax error while parsing value - unexpected ']'"), std::string::npos) << what;
  EXPECT_EQ(what.find("last read"), std::string::npos) << what;
  EXPECT_EQ(what.find("[json.exception"), std::string::npos) << what;
  const auto [f2, trailing] = load_error("params_trailing.json", "{\"a\": 1}\ngarbage\n");
  EXPECT_NE(trailing.find("line 2, column 1: malformed JSON: syntax error while parsing value - invalid literal; "
                          "expected end of input"), std::string::npos) << trailing;
  // An empty file and a directory are named as such, not as malformed JSON at line 1.
  EXPECT_NE(load_error("params_empty.json", " \n").second.find("params_empty.json: the scene file is empty"),
            std::string::npos);
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "mpsfx_params_dir.json";
  std::filesystem::create_directories(dir);
  try {
    Params::load_file(dir.string());
    ADD_FAILURE() << "a directory loaded";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory, not a scene file"), std::string::npos) << e.what();
  }
  std::filesystem::remove(dir);
}

TEST(Params, KeyGivenTwiceNamesItsPath) {
  // nlohmann keeps the last of two equal keys silently; the loader refuses the file instead.
  const auto [file, what] = load_error("params_dup.json",
                                       "{\"a\": 1, \"fluid\": [{\"x\": 1}, {\"b\": [1, {\"c\": 1, \"c\": 2}]}]}");
  EXPECT_EQ(file, "params_dup.json");
  EXPECT_NE(what.find("/fluid/1/b/1/c: key given twice"), std::string::npos) << what;
  // The same key in two objects is no repetition; keys inside strings and comments are not keys.
  const auto [f2, ok] = load_error("params_nodup.json",
                                   "{\"a\": {\"c\": 1}, \"b\": {\"c\": \"{\\\"c\\\": 2}\"} /* \"b\": 1 */}");
  EXPECT_EQ(ok, "(no error)");
}

TEST(Params, NestingTooDeepIsAnErrorNotACrash) {
  // 100 000 nested arrays overflowed the stack (a segfault); the loader stops at 64 levels and says where.
  const std::string deep = "{\"a\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  const auto [file, what] = load_error("params_deep.json", deep.c_str());
  EXPECT_NE(what.find("line 1, column 70: objects and arrays nested deeper than 64 levels"), std::string::npos) << what;
  // A line comment ends at \r as well (nlohmann's lexer): it must not hide what follows from the guard.
  const std::string hidden = "{\"a\": 1, //x\r \"b\": " + std::string(100000, '[') + std::string(100000, ']') + "}";
  EXPECT_NE(load_error("params_cr.json", hidden.c_str()).second.find("nested deeper than 64 levels"), std::string::npos);
  // Brackets inside strings and comments do not nest.
  const std::string text = "{\"a\": \"" + std::string(100, '[') + "\", // " + std::string(100, '{') + "\n \"b\": 1}";
  EXPECT_EQ(load_error("params_notdeep.json", text.c_str()).second, "(no error)");
}

TEST(Params, NumberBeyondTheDoubleRangeNamesTheFile) {
  // nlohmann's parser refuses 1e999 with an out_of_range error, not a parse_error: still the file and the reason.
  const auto [file, what] = load_error("params_overflow.json", "{\n  \"l0\": 1e999\n}\n");
  EXPECT_EQ(file, "params_overflow.json");
  EXPECT_NE(what.find("malformed JSON"), std::string::npos) << what;
  EXPECT_NE(what.find("1e999"), std::string::npos) << what;
  EXPECT_EQ(what.find("[json.exception"), std::string::npos) << what;
}
