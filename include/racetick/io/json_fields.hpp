// Load-time JSON field readers for every file racetick reads (configuration, weights, tracks,
// meta.json, log lines). A failure names the file, the field (a dotted path with array indices) and
// what was expected: "FILE: field 'a.b[3]': expected ..., got ...". A Source throws that message as
// std::runtime_error, or (the non-throwing flavour, for the log reader) keeps the first one.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace racetick::json_fields {

using Json = nlohmann::json;

inline constexpr double no_limit = std::numeric_limits<double>::infinity();

/// "<file>: field '<field>': expected <expected>[, got <got>]"; without "<file>: " when file is empty.
inline std::string message(std::string_view file, std::string_view field, std::string_view expected,
                           std::string_view got = {}) {
  std::string msg = file.empty() ? std::string() : std::string(file) + ": ";
  msg += "field '" + std::string(field.empty() ? std::string_view("<root>") : field) + "': expected " +
         std::string(expected);
  if (!got.empty()) msg += ", got " + std::string(got);
  return msg;
}

[[noreturn]] inline void fail(std::string_view file, std::string_view field, std::string_view expected,
                              std::string_view got = {}) {
  throw std::runtime_error(message(file, field, expected, got));
}

/// What a value is, for the "got" part: "string \"fast\"", "an array of 3", "null".
inline std::string describe(const Json& j) {
  if (j.is_array()) return "an array of " + std::to_string(j.size());
  if (j.is_object()) return "an object";
  if (j.is_null()) return "null";
  std::string s = j.dump();
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return std::string(j.type_name()) + " " + s;
}

/// The file a value comes from and what a bad value does. Built from a file name it throws (load
/// time); built with an error string it records the first message there and the readers return a
/// fallback (NaN, 0, empty), so a caller checks ok() once after reading a whole document.
class Source {
 public:
  // Implicit on purpose: a file name where a Source is expected means "throw".
  Source(std::string_view file) : file_(file) {}    // NOLINT(google-explicit-constructor)
  Source(const std::string& file) : file_(file) {}  // NOLINT(google-explicit-constructor)
  Source(const char* file) : file_(file) {}         // NOLINT(google-explicit-constructor)
  Source(std::string_view file, std::string& error) : file_(file), error_(&error) {}

  [[nodiscard]] std::string_view file() const noexcept { return file_; }
  [[nodiscard]] bool ok() const noexcept { return error_ == nullptr || error_->empty(); }
  /// Throws, or records the message when none is recorded yet.
  void fail(std::string_view field, std::string_view expected, std::string_view got = {}) const {
    if (error_ == nullptr) json_fields::fail(file_, field, expected, got);
    if (error_->empty()) *error_ = message(file_, field, expected, got);
  }

 private:
  std::string_view file_;
  std::string* error_ = nullptr;
};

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

/// The non-throwing flavour of load_file: the document, or nullopt with the message in `error`.
inline std::optional<Json> try_load_file(const std::string& path, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = path + ": cannot open file";
    return std::nullopt;
  }
  Json j = Json::parse(in, nullptr, false);
  if (j.is_discarded()) {
    error = path + ": not valid JSON";
    return std::nullopt;
  }
  return j;
}

inline std::string join(std::string_view prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : std::string(prefix) + "." + std::string(key);
}
inline std::string index(std::string_view field, std::size_t i) {
  return std::string(field) + "[" + std::to_string(i) + "]";
}

inline std::string range_text(const char* what, double lo, double hi) {
  return std::string(what) + " in [" + Json(lo).dump() + ", " + Json(hi).dump() + "]";
}

/// A finite number (optionally within [lo, hi]); NaN after a recorded failure.
inline double number(const Json& j, const Source& src, std::string_view field, double lo = -no_limit,
                     double hi = no_limit) {
  constexpr double bad = std::numeric_limits<double>::quiet_NaN();
  if (!j.is_number()) return src.fail(field, "a number", describe(j)), bad;
  const double v = j.get<double>();
  if (!std::isfinite(v)) return src.fail(field, "a finite number", describe(j)), bad;
  if (v < lo || v > hi) return src.fail(field, range_text("a number", lo, hi), describe(j)), bad;
  return v;
}

/// A number, or null read as NaN (log lines write a non-finite value as null).
inline double number_or_null(const Json& j, const Source& src, std::string_view field) {
  if (j.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!j.is_number()) {
    src.fail(field, "a number or null", describe(j));
    return std::numeric_limits<double>::quiet_NaN();
  }
  return j.get<double>();
}

inline long long integer64(const Json& j, const Source& src, std::string_view field,
                           long long lo = std::numeric_limits<long long>::min(),
                           long long hi = std::numeric_limits<long long>::max()) {
  if (!j.is_number_integer()) return src.fail(field, "an integer", describe(j)), 0;
  const auto v = j.get<long long>();
  if (v < lo || v > hi) {
    src.fail(field, "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", describe(j));
    return 0;
  }
  return v;
}

inline int integer(const Json& j, const Source& src, std::string_view field,
                   int lo = std::numeric_limits<int>::min(), int hi = std::numeric_limits<int>::max()) {
  return static_cast<int>(integer64(j, src, field, lo, hi));
}

/// A non-negative integer (sequence numbers, counts).
inline std::uint64_t unsigned_integer(const Json& j, const Source& src, std::string_view field) {
  if (!j.is_number_unsigned()) return src.fail(field, "a non-negative integer", describe(j)), 0;
  return j.get<std::uint64_t>();
}

inline bool boolean(const Json& j, const Source& src, std::string_view field) {
  if (!j.is_boolean()) return src.fail(field, "a boolean", describe(j)), false;
  return j.get<bool>();
}

inline std::string string(const Json& j, const Source& src, std::string_view field) {
  if (!j.is_string()) return src.fail(field, "a string", describe(j)), std::string();
  return j.get<std::string>();
}

inline const Json& null_value() {
  static const Json null;
  return null;
}

inline const Json& object(const Json& j, const Source& src, std::string_view field) {
  if (!j.is_object()) src.fail(field, "an object", describe(j));
  return j;
}

/// An array, of exactly `size` elements when size is given.
inline const Json& array(const Json& j, const Source& src, std::string_view field,
                         std::optional<std::size_t> size = std::nullopt) {
  if (!j.is_array()) {
    src.fail(field, size ? "an array of " + std::to_string(*size) : std::string("an array"), describe(j));
  } else if (size && j.size() != *size) {
    src.fail(field, "an array of " + std::to_string(*size), describe(j));
  }
  return j;
}

/// obj[key]; a missing key fails ("a value (missing key)") and reads as null.
inline const Json& member(const Json& obj, const Source& src, std::string_view prefix, const char* key) {
  if (!obj.is_object() || !obj.contains(key)) {
    src.fail(join(prefix, key), "a value (missing key)");
    return null_value();
  }
  return obj.at(key);
}

/// Fails on a key outside `allowed`: a typo in a gain name must not silently fall back to a default.
inline void only_keys(const Json& obj, const Source& src, std::string_view prefix,
                      std::initializer_list<std::string_view> allowed) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || it.key() == a;
    if (!ok) src.fail(join(prefix, it.key()), "no such field (unknown key)");
  }
}

/// Sets `out` from obj[key] when present (a documented default stays otherwise).
inline void optional_number(const Json& obj, const Source& src, std::string_view prefix, const char* key,
                            double& out, double lo = -no_limit, double hi = no_limit) {
  if (obj.contains(key)) out = number(obj.at(key), src, join(prefix, key), lo, hi);
}

/// N finite numbers within [lo, hi]; element failures name the index ("gates[2].position_ned_m[1]").
template <std::size_t N>
std::array<double, N> numbers(const Json& j, const Source& src, std::string_view field, double lo = -no_limit,
                              double hi = no_limit) {
  std::array<double, N> out{};
  out.fill(std::numeric_limits<double>::quiet_NaN());
  if (!j.is_array() || j.size() != N) {
    src.fail(field, "an array of " + std::to_string(N) + " numbers", describe(j));
    return out;
  }
  for (std::size_t i = 0; i < N; ++i) out[i] = number(j[i], src, index(field, i), lo, hi);
  return out;
}

/// N numbers where null stands for a non-finite value (log lines).
template <std::size_t N>
std::array<double, N> numbers_or_null(const Json& j, const Source& src, std::string_view field) {
  std::array<double, N> out{};
  out.fill(std::numeric_limits<double>::quiet_NaN());
  if (!j.is_array() || j.size() != N) {
    src.fail(field, "an array of " + std::to_string(N) + " numbers", describe(j));
    return out;
  }
  for (std::size_t i = 0; i < N; ++i) out[i] = number_or_null(j[i], src, index(field, i));
  return out;
}

inline Eigen::Vector3d vec3(const Json& j, const Source& src, std::string_view field, double lo = -no_limit,
                            double hi = no_limit) {
  const auto a = numbers<3>(j, src, field, lo, hi);
  return {a[0], a[1], a[2]};
}

/// A quaternion serialised [w, x, y, z] (Hamilton), as read (not normalised).
inline Eigen::Quaterniond quaternion(const Json& j, const Source& src, std::string_view field) {
  const auto a = numbers<4>(j, src, field);
  return {a[0], a[1], a[2], a[3]};
}

inline Json to_json(const Eigen::Vector3d& v) {
  return Json::array({v.x(), v.y(), v.z()});
}
inline Json to_json(const Eigen::Quaterniond& q) {
  return Json::array({q.w(), q.x(), q.y(), q.z()});
}

}  // namespace racetick::json_fields
