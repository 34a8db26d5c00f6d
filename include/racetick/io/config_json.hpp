// One table per configuration struct drives both directions: a struct's `fields(v, config)` (beside
// the struct) names each member once with its JSON key and valid range; ConfigWriter turns it into
// JSON (meta.json, config files) and ConfigReader reads it back, with json_fields' messages. Keys a
// reader may meet that are not fields are declared in the table too (v.allow), so a strict reader
// rejects a typo while a lenient one (meta.json, which hosts extend) skips unknown keys.
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "racetick/io/json_fields.hpp"
#include "racetick/io/track_map_json.hpp"

namespace racetick {

/// Writes a config through its fields() table.
class ConfigWriter {
 public:
  static constexpr bool reads = false;

  void field(const char* key, const double& v, double = 0.0, double = 0.0) { (*cur_)[key] = v; }
  void field(const char* key, const int& v, int = 0, int = 0) { (*cur_)[key] = v; }
  void field(const char* key, const bool& v) { (*cur_)[key] = v; }
  void field(const char* key, const std::string& v) { (*cur_)[key] = v; }
  void field(const char* key, const Eigen::Vector3d& v, double = 0.0, double = 0.0) {
    (*cur_)[key] = json_fields::to_json(v);
  }
  template <std::size_t N>
  void field(const char* key, const std::array<double, N>& v) {
    (*cur_)[key] = v;
  }
  /// A rigid transform as its row-major 4x4 matrix.
  void field(const char* key, const Eigen::Isometry3d& T) {
    json_fields::Json rows = json_fields::Json::array();
    const Eigen::Matrix4d M = T.matrix();
    for (int r = 0; r < 4; ++r) rows.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
    (*cur_)[key] = rows;
  }
  /// A track map, when there is one, in the track-file schema.
  void field(const char* key, const std::optional<TrackMap>& t) {
    if (t) (*cur_)[key] = track_map_to_json(*t);
  }
  template <class F>
  void section(const char* key, F&& body) {
    json_fields::Json sub = json_fields::Json::object();
    json_fields::Json* parent = std::exchange(cur_, &sub);
    body();
    cur_ = parent;
    (*cur_)[key] = std::move(sub);
  }
  template <class Sub>
  void group(const char* key, Sub& sub) {
    section(key, [&] { fields(*this, sub); });
  }
  void allow(const char*) {}
  void check(bool, const char*, const std::string&, double) {}
  /// A file's format tag: written as "format" and "version".
  void format(const char* name, int version) {
    (*cur_)["format"] = name;
    (*cur_)["version"] = version;
  }

  [[nodiscard]] json_fields::Json take() { return std::move(root_); }

 private:
  json_fields::Json root_ = json_fields::Json::object();
  json_fields::Json* cur_ = &root_;
};

/// Reads a config through its fields() table: a present key is checked and read, an absent one
/// keeps the member's value (the defaults). Strict: a key the table does not name is an error.
class ConfigReader {
 public:
  static constexpr bool reads = true;

  ConfigReader(const json_fields::Json& j, json_fields::Source src, std::string prefix, bool strict)
      : src_(src), strict_(strict) {
    json_fields::object(j, src_, prefix);
    if (j.is_object()) stack_.push_back(Level{&j, std::move(prefix), {}});
  }

  void field(const char* key, double& v, double lo = -json_fields::no_limit,
             double hi = json_fields::no_limit) {
    if (const auto* j = find(key)) v = json_fields::number(*j, src_, path(key), lo, hi);
  }
  void field(const char* key, int& v, int lo = std::numeric_limits<int>::min(),
             int hi = std::numeric_limits<int>::max()) {
    if (const auto* j = find(key)) v = json_fields::integer(*j, src_, path(key), lo, hi);
  }
  void field(const char* key, bool& v) {
    if (const auto* j = find(key)) v = json_fields::boolean(*j, src_, path(key));
  }
  void field(const char* key, std::string& v) {
    if (const auto* j = find(key)) v = json_fields::string(*j, src_, path(key));
  }
  void field(const char* key, Eigen::Vector3d& v, double lo = -json_fields::no_limit,
             double hi = json_fields::no_limit) {
    if (const auto* j = find(key)) v = json_fields::vec3(*j, src_, path(key), lo, hi);
  }
  template <std::size_t N>
  void field(const char* key, std::array<double, N>& v) {
    if (const auto* j = find(key)) v = json_fields::numbers<N>(*j, src_, path(key));
  }
  void field(const char* key, Eigen::Isometry3d& T) {
    const auto* j = find(key);
    if (!j) return;
    const std::string f = path(key);
    json_fields::array(*j, src_, f, 4);
    if (!j->is_array() || j->size() != 4) return;
    Eigen::Matrix4d M;
    for (std::size_t r = 0; r < 4; ++r) {
      const auto row = json_fields::numbers<4>((*j)[r], src_, json_fields::index(f, r));
      for (std::size_t c = 0; c < 4; ++c)
        M(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = row[c];
    }
    T.matrix() = M;
  }
  void field(const char* key, std::optional<TrackMap>& t) {
    if (const auto* j = find(key)) t = track_map_from_json(*j, src_, path(key));
  }
  template <class F>
  void section(const char* key, F&& body) {
    const auto* j = find(key);
    if (!j) return;
    const std::string f = path(key);
    json_fields::object(*j, src_, f);
    if (!j->is_object()) return;
    stack_.push_back(Level{j, f, {}});
    body();
    finish_level();
  }
  template <class Sub>
  void group(const char* key, Sub& sub) {
    section(key, [&] { fields(*this, sub); });
  }
  /// A key the file may carry that is no field (a description).
  void allow(const char* key) { (void)find(key); }
  /// A rule between fields: fails naming `key` when `ok` is false.
  void check(bool ok, const char* key, const std::string& expected, double got) {
    if (!ok) src_.fail(path(key), expected, json_fields::Json(got).dump());
  }
  /// The file's format tag, when present, must be this one.
  void format(const char* name, int version) {
    if (const auto* j = find("format")) {
      if (json_fields::string(*j, src_, path("format")) != name)
        src_.fail(path("format"), std::string("\"") + name + "\"", json_fields::describe(*j));
    }
    if (const auto* j = find("version")) {
      if (json_fields::integer(*j, src_, path("version"), 0, 1 << 20) != version)
        src_.fail(path("version"), std::to_string(version), json_fields::describe(*j));
    }
  }
  /// Ends the read: a strict reader rejects the root's unknown keys.
  void finish() {
    if (stack_.size() == 1) finish_level();
  }

 private:
  struct Level {
    const json_fields::Json* json;
    std::string prefix;
    std::vector<std::string_view> seen;
  };

  const json_fields::Json* find(const char* key) {
    if (stack_.empty()) return nullptr;
    Level& l = stack_.back();
    l.seen.emplace_back(key);
    const auto it = l.json->find(key);
    return it == l.json->end() ? nullptr : &*it;
  }
  [[nodiscard]] std::string path(const char* key) const {
    return json_fields::join(stack_.empty() ? std::string_view() : stack_.back().prefix, key);
  }
  void finish_level() {
    const Level& l = stack_.back();
    if (strict_) {
      for (auto it = l.json->begin(); it != l.json->end(); ++it) {
        bool known = false;
        for (std::string_view k : l.seen) known = known || k == it.key();
        if (!known) src_.fail(json_fields::join(l.prefix, it.key()), "no such field (unknown key)");
      }
    }
    stack_.pop_back();
  }

  json_fields::Source src_;
  bool strict_;
  std::vector<Level> stack_;
};

/// The config as JSON, through its fields() table.
template <class Config>
json_fields::Json config_to_json(const Config& c) {
  ConfigWriter w;
  Config copy = c;  // the table takes a mutable reference (the reader's direction); the writer only reads
  fields(w, copy);
  return w.take();
}

/// Reads `j` (the object at `prefix` in the file `src` names) into `c` through its fields() table.
template <class Config>
void config_from_json(const json_fields::Json& j, const json_fields::Source& src, std::string prefix,
                      Config& c, bool strict) {
  ConfigReader r(j, src, std::move(prefix), strict);
  fields(r, c);
  r.finish();
}

}  // namespace racetick
