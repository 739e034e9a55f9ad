// Output helpers: the HDF5 time series reads back exactly (also after a flush with the writer
// still open, as when a run dies later); summary JSON parses with a strict RFC 8259 parser and
// every value (doubles to the last bit, 64-bit integers, escaped strings) reads back exactly.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cctype>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/time_series_file.hpp"

using namespace lbmlsm;

namespace {
std::vector<double> read_doubles(const std::string& path, const std::string& dataset) {
  // Same locking flags as the writer: HDF5 refuses to open one file twice in a process with
  // different flags (other processes may use the default; see the launcher test).
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access);
  H5Pclose(access);
  EXPECT_GE(file, 0);
  hid_t d = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(d);
  hssize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<double> v(static_cast<std::size_t>(n));
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(file);
  return v;
}

// A strict JSON parser (RFC 8259), the oracle for JsonObject: no dependency offers one in C++,
// and it must be independent of the writer. It refuses what Python's json.loads would let
// through (NaN, Infinity) and anything else outside the grammar: trailing commas, leading zeros,
// control characters in strings, unknown escapes, text after the value, duplicate keys.
struct Json {
  enum Kind { kNull, kBool, kNumber, kString, kArray, kObject } kind = kNull;
  bool boolean = false;
  double number = 0;
  std::string text;  // a string's value, or a number's literal text
  std::vector<Json> array;
  std::vector<std::pair<std::string, Json>> object;  // in file order

  const Json& operator[](const std::string& key) const {
    for (const auto& [k, v] : object)
      if (k == key) return v;
    throw std::runtime_error("no key '" + key + "'");
  }
  bool is_integer() const { return kind == kNumber && text.find_first_of(".eE") == std::string::npos; }
};

class JsonParser {
 public:
  static Json parse(const std::string& text) {
    JsonParser p(text);
    p.whitespace();
    Json value = p.value();
    p.whitespace();
    if (p.pos_ != text.size()) p.fail("text after the value");
    return value;
  }

 private:
  explicit JsonParser(const std::string& text) : s_(text) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw std::runtime_error("JSON error at offset " + std::to_string(pos_) + ": " + what);
  }
  char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected '") + c + "'");
    ++pos_;
  }
  void whitespace() {
    while (peek() == ' ' || peek() == '\t' || peek() == '\n' || peek() == '\r') ++pos_;
  }
  void literal(const char* word) {
    if (s_.compare(pos_, std::strlen(word), word) != 0) fail(std::string("expected ") + word);
    pos_ += std::strlen(word);
  }

  Json value() {
    Json v;
    switch (peek()) {
      case '{': v.kind = Json::kObject; object(v); break;
      case '[': v.kind = Json::kArray; array(v); break;
      case '"': v.kind = Json::kString; v.text = string(); break;
      case 't': v.kind = Json::kBool; v.boolean = true; literal("true"); break;
      case 'f': v.kind = Json::kBool; literal("false"); break;
      case 'n': literal("null"); break;
      default: v.kind = Json::kNumber; number(v);
    }
    return v;
  }

  void object(Json& v) {
    expect('{');
    whitespace();
    if (peek() == '}') { ++pos_; return; }
    for (;;) {
      whitespace();
      if (peek() != '"') fail("expected a string key");
      std::string key = string();
      for (const auto& entry : v.object)
        if (entry.first == key) fail("duplicate key '" + key + "'");
      whitespace();
      expect(':');
      whitespace();
      v.object.emplace_back(key, value());
      whitespace();
      if (peek() == '}') { ++pos_; return; }
      expect(',');
    }
  }

  void array(Json& v) {
    expect('[');
    whitespace();
    if (peek() == ']') { ++pos_; return; }
    for (;;) {
      whitespace();
      v.array.push_back(value());
      whitespace();
      if (peek() == ']') { ++pos_; return; }
      expect(',');
    }
  }

  unsigned hex4() {
    unsigned code = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = peek();
      if (!std::isxdigit(static_cast<unsigned char>(c))) fail("bad \\u escape");
      code = 16 * code + static_cast<unsigned>(std::isdigit(static_cast<unsigned char>(c)) ? c - '0' : (c | 0x20) - 'a' + 10);
      ++pos_;
    }
    return code;
  }

  static void append_utf8(std::string& out, unsigned code) {
    if (code < 0x80) {
      out += static_cast<char>(code);
    } else if (code < 0x800) {
      out += static_cast<char>(0xc0 | (code >> 6));
      out += static_cast<char>(0x80 | (code & 0x3f));
    } else if (code < 0x10000) {
      out += static_cast<char>(0xe0 | (code >> 12));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (code & 0x3f));
    } else {
      out += static_cast<char>(0xf0 | (code >> 18));
      out += static_cast<char>(0x80 | ((code >> 12) & 0x3f));
      out += static_cast<char>(0x80 | ((code >> 6) & 0x3f));
      out += static_cast<char>(0x80 | (code & 0x3f));
    }
  }

  std::string string() {
    expect('"');
    std::string out;
    for (;;) {
      if (pos_ >= s_.size()) fail("unterminated string");
      const char c = s_[pos_++];
      if (c == '"') return out;
      if (static_cast<unsigned char>(c) < 0x20) fail("raw control character in a string");
      if (c != '\\') { out += c; continue; }
      const char e = peek();
      ++pos_;
      switch (e) {
        case '"': out += '"'; break;
        case '\\': out += '\\'; break;
        case '/': out += '/'; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned code = hex4();
          if (code >= 0xd800 && code < 0xdc00) {  // a surrogate pair
            literal("\\u");
            const unsigned low = hex4();
            if (low < 0xdc00 || low >= 0xe000) fail("unpaired surrogate");
            code = 0x10000 + ((code - 0xd800) << 10) + (low - 0xdc00);
          } else if (code >= 0xdc00 && code < 0xe000) {
            fail("unpaired surrogate");
          }
          append_utf8(out, code);
          break;
        }
        default: --pos_; fail("unknown escape");
      }
    }
  }

  // number = [ "-" ] ( "0" / digit1-9 *digit ) [ "." 1*digit ] [ ( "e" / "E" ) [ "+" / "-" ] 1*digit ]
  void number(Json& v) {
    const std::size_t begin = pos_;
    auto digits = [&] {
      const std::size_t first = pos_;
      while (std::isdigit(static_cast<unsigned char>(peek()))) ++pos_;
      if (pos_ == first) fail("expected a digit");
    };
    if (peek() == '-') ++pos_;
    if (peek() == '0') {
      ++pos_;
      if (std::isdigit(static_cast<unsigned char>(peek()))) fail("leading zero");
    } else {
      digits();
    }
    if (peek() == '.') { ++pos_; digits(); }
    if (peek() == 'e' || peek() == 'E') {
      ++pos_;
      if (peek() == '+' || peek() == '-') ++pos_;
      digits();
    }
    v.text = s_.substr(begin, pos_ - begin);
    v.number = std::strtod(v.text.c_str(), nullptr);  // correctly rounded (glibc)
  }

  const std::string& s_;
  std::size_t pos_ = 0;
};

bool same_bits(double a, double b) {
  std::uint64_t x, y;
  std::memcpy(&x, &a, sizeof x);
  std::memcpy(&y, &b, sizeof y);
  return x == y;
}

// Doubles that need all 17 significant digits, the extremes of the range, and -0.
std::vector<double> hard_doubles() {
  std::vector<double> v = {0.0, -0.0, 0.1, 0.1 + 0.2, 1.0 / 3.0, M_PI, -1.5e-7, 1e22, 1e23,
                           std::nextafter(1.0, 2.0), std::nextafter(1.0, 0.0), DBL_MAX, -DBL_MAX,
                           DBL_MIN, 4.9406564584124654e-324 /* smallest subnormal */,
                           9007199254740993.0 /* 2^53 + 1 rounds to 2^53 */, 67.5, 11.25, 1.0 / 6.0};
  // And 2000 doubles with random bit patterns (every exponent), fixed seed.
  std::mt19937_64 random(12345);
  while (v.size() < 2019) {
    const std::uint64_t bits = random();
    double d;
    std::memcpy(&d, &bits, sizeof d);
    if (std::isfinite(d)) v.push_back(d);
  }
  return v;
}
}  // namespace

TEST(TimeSeriesFile, RowsReadBackExactlyAfterFlush) {
  const std::string path = "/tmp/lbmlsm-test-series-" + std::to_string(::getpid()) + ".h5";
  {
    TimeSeriesFile file(path, "observables");
    int step = file.add_column("step", 1, "1", "step", true);
    int value = file.add_column("value", 1, "dx", "a value");
    int vec = file.add_column("vec", 3, "dx/dt", "a vector");
    for (int i = 0; i < 2500; ++i) {
      file.set(step, i);
      file.set(value, std::sin(0.1 * i));
      const double v[3] = {1.0 * i, 2.0 * i, 3.0 * i};
      file.set(vec, v);
      file.commit_row();
    }
    file.flush();
    // Read while the writer is still open: what a crash after this point leaves behind.
    auto values = read_doubles(path, "/observables/value");
    ASSERT_EQ(values.size(), 2500u);
    for (int i = 0; i < 2500; ++i) EXPECT_EQ(values[i], std::sin(0.1 * i));
    auto steps = read_doubles(path, "/observables/step");
    EXPECT_EQ(steps[2499], 2499.0);
    auto vecs = read_doubles(path, "/observables/vec");
    ASSERT_EQ(vecs.size(), 7500u);
    EXPECT_EQ(vecs[3 * 100 + 2], 300.0);
  }
  std::remove(path.c_str());
}

TEST(JsonParser, RefusesWhatIsNotJson) {
  // The oracle itself: each of these is outside RFC 8259 and must be refused.
  for (const char* bad : {"{\"a\": 1,}", "[1, 2,]", "{a: 1}", "[01]", "[1.]", "[.5]", "[1e]",
                          "[NaN]", "[Infinity]", "[-]", "{\"a\" 1}", "[\"\x01\"]", "[\"\\x\"]",
                          "[\"\\ud800\"]", "[1] 2", "{\"a\": 1, \"a\": 2}", "", "[tru]", "'a'"}) {
    EXPECT_THROW(JsonParser::parse(bad), std::runtime_error) << bad;
  }
  const Json ok = JsonParser::parse(" {\"a\": [-0.5e+2, 0, true, null, \"\\u00e9\\ud83d\\ude00\\/\"]} ");
  EXPECT_EQ(ok["a"].array[0].number, -50.0);
  EXPECT_EQ(ok["a"].array[3].kind, Json::kNull);
  EXPECT_EQ(ok["a"].array[4].text, "\xc3\xa9\xf0\x9f\x98\x80/");
}

TEST(JsonObject, DoublesRoundTripToTheLastBit) {
  // %.17g is enough digits for any double; %.16g (or %g) would lose 0.1 + 0.2, 1/3, ...
  const std::vector<double> values = hard_doubles();
  JsonObject o;
  for (std::size_t i = 0; i < values.size(); ++i) o.set("d" + std::to_string(i), values[i]);
  o.set("list", values);
  const Json parsed = JsonParser::parse(o.dump());
  ASSERT_EQ(parsed.kind, Json::kObject);
  ASSERT_EQ(parsed.object.size(), values.size() + 1);
  const Json& list = parsed["list"];
  ASSERT_EQ(list.array.size(), values.size());
  int mismatches = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const Json& scalar = parsed.object[i].second;
    ASSERT_EQ(parsed.object[i].first, "d" + std::to_string(i));  // order kept
    ASSERT_EQ(scalar.kind, Json::kNumber);
    for (const Json* read : {&scalar, &list.array[i]}) {
      if (same_bits(read->number, values[i])) continue;
      if (++mismatches <= 5) ADD_FAILURE() << "index " << i << ": " << read->text << " does not read back";
    }
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_TRUE(std::signbit(parsed["d1"].number));  // -0 stays -0
}

TEST(JsonObject, IntegersNonFiniteAndBooleans) {
  JsonObject o;
  o.set("max", LLONG_MAX).set("min", LLONG_MIN).set("odd", 9007199254740993LL).set("int", 7);
  o.set("long", -12L).set("nan", NAN).set("inf", INFINITY).set("minus_inf", -INFINITY);
  o.set("list", std::vector<double>{1, NAN, -INFINITY}).set("empty_list", std::vector<double>{});
  o.set_bool("yes", true).set_bool("no", false).set_null("nothing");
  const Json p = JsonParser::parse(o.dump());
  // 64-bit integers are written as integer literals, exactly (no trip through a double).
  EXPECT_TRUE(p["max"].is_integer());
  EXPECT_EQ(std::stoll(p["max"].text), LLONG_MAX);
  EXPECT_EQ(std::stoll(p["min"].text), LLONG_MIN);
  EXPECT_EQ(std::stoll(p["odd"].text), 9007199254740993LL);
  EXPECT_EQ(p["int"].text, "7");
  EXPECT_EQ(p["long"].text, "-12");
  // JSON has no NaN or infinity: they become null.
  for (const char* key : {"nan", "inf", "minus_inf", "nothing"}) EXPECT_EQ(p[key].kind, Json::kNull) << key;
  ASSERT_EQ(p["list"].array.size(), 3u);
  EXPECT_EQ(p["list"].array[0].number, 1.0);
  EXPECT_EQ(p["list"].array[1].kind, Json::kNull);
  EXPECT_EQ(p["list"].array[2].kind, Json::kNull);
  EXPECT_EQ(p["empty_list"].kind, Json::kArray);
  EXPECT_TRUE(p["empty_list"].array.empty());
  EXPECT_EQ(p["yes"].kind, Json::kBool);
  EXPECT_TRUE(p["yes"].boolean);
  EXPECT_FALSE(p["no"].boolean);
}

TEST(JsonObject, NestedObjectsAndEscapes) {
  std::string controls;
  for (char c = 1; c < 0x20; ++c) controls += c;
  const std::string tricky = "say \"hi\"\n\\ \t\r/" + controls + " \xcf\x81_s = 11.25 \xc3\x85 \x7f";
  JsonObject inner;
  inner.set("a", 1.5).set_bool("ok", true).set(tricky, tricky);
  JsonObject o;
  o.set("name", "say \"hi\"\n").set("inner", inner).set("list", std::vector<double>{1, NAN});
  o.set("objects", std::vector<JsonObject>{inner, JsonObject{}, inner});
  o.set("no_objects", std::vector<JsonObject>{}).set("empty", JsonObject{});
  o.set("strings", std::vector<std::string>{tricky, "", "plain"});
  const std::string text = o.dump();
  EXPECT_NE(text.find("\"say \\\"hi\\\"\\n\""), std::string::npos) << text;
  EXPECT_NE(text.find("[1, null]"), std::string::npos) << text;

  const Json p = JsonParser::parse(text);
  EXPECT_EQ(p["name"].text, "say \"hi\"\n");
  auto check_inner = [&](const Json& j) {
    ASSERT_EQ(j.kind, Json::kObject);
    ASSERT_EQ(j.object.size(), 3u);
    EXPECT_EQ(j["a"].number, 1.5);
    EXPECT_TRUE(j["ok"].boolean);
    EXPECT_EQ(j.object[2].first, tricky);  // keys are escaped too
    EXPECT_EQ(j.object[2].second.text, tricky);
  };
  check_inner(p["inner"]);
  ASSERT_EQ(p["objects"].array.size(), 3u);
  check_inner(p["objects"].array[0]);
  EXPECT_EQ(p["objects"].array[1].kind, Json::kObject);
  EXPECT_TRUE(p["objects"].array[1].object.empty());
  check_inner(p["objects"].array[2]);
  EXPECT_EQ(p["no_objects"].kind, Json::kArray);
  EXPECT_TRUE(p["no_objects"].array.empty());
  EXPECT_EQ(p["empty"].kind, Json::kObject);
  EXPECT_TRUE(p["empty"].object.empty());
  ASSERT_EQ(p["strings"].array.size(), 3u);
  EXPECT_EQ(p["strings"].array[0].text, tricky);
  EXPECT_EQ(p["strings"].array[1].text, "");
  EXPECT_EQ(p["strings"].array[2].text, "plain");
  EXPECT_EQ(JsonParser::parse(JsonObject{}.dump()).kind, Json::kObject);
}

TEST(JsonObject, WriteLeavesOneParsableFile) {
  const std::string path = "/tmp/lbmlsm-test-summary-" + std::to_string(::getpid()) + ".json";
  JsonObject o;
  o.set("status", "completed").set("frequency_measured", 0.1 + 0.2).set("steps", 2000);
  o.write(path);
  std::ifstream in(path);
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  const Json p = JsonParser::parse(text);
  EXPECT_EQ(p["status"].text, "completed");
  EXPECT_TRUE(same_bits(p["frequency_measured"].number, 0.1 + 0.2));
  EXPECT_EQ(p["steps"].text, "2000");
  EXPECT_FALSE(std::ifstream(path + ".tmp").good());  // the temporary was renamed
  std::remove(path.c_str());
}
