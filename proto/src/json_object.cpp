#include "lbmlsm/common/json_object.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

std::string JsonObject::quote(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string JsonObject::number(double v) {
  if (!std::isfinite(v)) return "null";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

JsonObject& JsonObject::set(const std::string& key, const std::string& value) {
  entries_.emplace_back(key, quote(value));
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, double value) {
  entries_.emplace_back(key, number(value));
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, long long value) {
  entries_.emplace_back(key, std::to_string(value));
  return *this;
}
JsonObject& JsonObject::set_bool(const std::string& key, bool value) {
  entries_.emplace_back(key, value ? "true" : "false");
  return *this;
}
JsonObject& JsonObject::set_null(const std::string& key) {
  entries_.emplace_back(key, "null");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const JsonObject& value) {
  entries_.emplace_back(key, value);
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::vector<std::string>& values) {
  std::string s = "[";
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + quote(values[i]);
  entries_.emplace_back(key, s + "]");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::vector<double>& values) {
  std::string s = "[";
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + number(values[i]);
  entries_.emplace_back(key, s + "]");
  return *this;
}
JsonObject& JsonObject::set(const std::string& key, const std::vector<JsonObject>& values) {
  entries_.emplace_back(key, values);
  return *this;
}

std::string JsonObject::dump(int indent) const {
  if (entries_.empty()) return "{}";
  const std::string pad(indent + 2, ' ');
  std::ostringstream s;
  s << "{\n";
  for (std::size_t i = 0; i < entries_.size(); ++i) {
    const auto& [key, value] = entries_[i];
    s << pad << quote(key) << ": ";
    if (const auto* scalar = std::get_if<std::string>(&value)) {
      s << *scalar;
    } else if (const auto* object = std::get_if<JsonObject>(&value)) {
      s << object->dump(indent + 2);
    } else {
      const auto& objects = std::get<std::vector<JsonObject>>(value);
      if (objects.empty()) {
        s << "[]";
      } else {
        s << "[\n";
        for (std::size_t k = 0; k < objects.size(); ++k)
          s << pad << "  " << objects[k].dump(indent + 4) << (k + 1 < objects.size() ? ",\n" : "\n");
        s << pad << "]";
      }
    }
    s << (i + 1 < entries_.size() ? ",\n" : "\n");
  }
  s << std::string(indent, ' ') << "}";
  return s.str();
}

void JsonObject::write(const std::string& path) const {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary);
    LBMLSM_CHECK(out.good(), "cannot write '" << temporary << "'");
    out << dump(0) << "\n";
  }
  LBMLSM_CHECK(std::rename(temporary.c_str(), path.c_str()) == 0,
               "cannot rename '" << temporary << "' to '" << path << "'");
}

}  // namespace lbmlsm
