// Load-time JSON helpers for the control area's configuration and weights files: every failure
// throws std::runtime_error naming the file, the field (a dotted path) and what was expected.
// Load time only; nothing here is called from the hot path.
#pragma once

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>

namespace racetick::json_fields {

using Json = nlohmann::json;

/// "<file>: field '<field>': expected <expected>[, got <got>]".
[[noreturn]] inline void fail(std::string_view file, std::string_view field, std::string_view expected,
                              std::string_view got = {}) {
  std::string msg =
      std::string(file) + ": field '" + std::string(field) + "': expected " + std::string(expected);
  if (!got.empty()) msg += ", got " + std::string(got);
  throw std::runtime_error(msg);
}

inline std::string describe(const Json& j) {
  std::string s = j.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return std::string(j.type_name()) + " " + s;
}

/// Reads and parses a JSON file; the message names the file on open or parse failure.
inline Json load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open file");
  try {
    return Json::parse(in);
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(path + ": not valid JSON: " + e.what());
  }
}

inline std::string join(std::string_view prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : std::string(prefix) + "." + std::string(key);
}

/// A finite number (optionally within [lo, hi]).
inline double number(const Json& j, std::string_view file, std::string_view field, double lo = -HUGE_VAL,
                     double hi = HUGE_VAL) {
  if (!j.is_number()) fail(file, field, "a number", describe(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(file, field, "a finite number", describe(j));
  if (v < lo || v > hi) {
    fail(file, field, "a number in [" + Json(lo).dump() + ", " + Json(hi).dump() + "]", describe(j));
  }
  return v;
}

inline int integer(const Json& j, std::string_view file, std::string_view field, int lo, int hi) {
  if (!j.is_number_integer()) fail(file, field, "an integer", describe(j));
  const auto v = j.get<long long>();
  if (v < lo || v > hi) {
    fail(file, field, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", describe(j));
  }
  return static_cast<int>(v);
}

inline std::string string(const Json& j, std::string_view file, std::string_view field) {
  if (!j.is_string()) fail(file, field, "a string", describe(j));
  return j.get<std::string>();
}

inline const Json& object(const Json& j, std::string_view file, std::string_view field) {
  if (!j.is_object())
    fail(file, field.empty() ? std::string_view("<root>") : field, "an object", describe(j));
  return j;
}

inline const Json& member(const Json& obj, std::string_view file, std::string_view prefix, const char* key) {
  if (!obj.contains(key)) fail(file, join(prefix, key), "a value (missing key)");
  return obj.at(key);
}

/// Fails on a key outside `allowed`: a typo in a gain name must not silently fall back to a default.
inline void only_keys(const Json& obj, std::string_view file, std::string_view prefix,
                      std::initializer_list<std::string_view> allowed) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || it.key() == a;
    if (!ok) fail(file, join(prefix, it.key()), "no such field (unknown key)");
  }
}

/// Sets `out` from obj[key] when present (a documented default stays otherwise).
inline void optional_number(const Json& obj, std::string_view file, std::string_view prefix, const char* key,
                            double& out, double lo = -HUGE_VAL, double hi = HUGE_VAL) {
  if (obj.contains(key)) out = number(obj.at(key), file, join(prefix, key), lo, hi);
}

}  // namespace racetick::json_fields
