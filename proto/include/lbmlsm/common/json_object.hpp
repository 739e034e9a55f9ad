#pragma once
/// @file json_object.hpp
/// A small ordered JSON object builder for summary files (no parsing).
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace lbmlsm {

class JsonObject {
 public:
  JsonObject& set(const std::string& key, const std::string& value);
  JsonObject& set(const std::string& key, const char* value) { return set(key, std::string(value)); }
  JsonObject& set(const std::string& key, double value);
  JsonObject& set(const std::string& key, long long value);
  JsonObject& set(const std::string& key, int value) { return set(key, static_cast<long long>(value)); }
  JsonObject& set(const std::string& key, long value) { return set(key, static_cast<long long>(value)); }
  JsonObject& set_bool(const std::string& key, bool value);
  JsonObject& set(const std::string& key, const JsonObject& value);
  JsonObject& set(const std::string& key, const std::vector<std::string>& values);
  JsonObject& set(const std::string& key, const std::vector<double>& values);
  JsonObject& set(const std::string& key, const std::vector<JsonObject>& values);
  JsonObject& set_null(const std::string& key);

  /// Pretty-printed JSON text.
  std::string dump(int indent = 0) const;

  /// Writes dump() to `path` atomically (temporary file + rename).
  void write(const std::string& path) const;

  static std::string quote(const std::string& s);
  static std::string number(double v);  // non-finite values become null

 private:
  // A value is a rendered scalar/array of scalars, a nested object or an array of objects.
  using Value = std::variant<std::string, JsonObject, std::vector<JsonObject>>;
  std::vector<std::pair<std::string, Value>> entries_;
};

}  // namespace lbmlsm
