#include "racetick/io/json_fields.hpp"

#include <fstream>
#include <string>

#include "support/catch.hpp"

namespace jf = racetick::json_fields;
using nlohmann::json;

namespace {
std::string thrown(const auto& read) {
  try {
    read();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE(
    "json_fields: a message names the file, the field path with its index, the expectation and the value") {
  const json j = json::parse(R"({"a": {"b": [0, 1, 2, "x"]}})");
  CHECK(thrown([&] { (void)jf::numbers<4>(j["a"]["b"], "cfg.json", "a.b"); }) ==
        "cfg.json: field 'a.b[3]': expected a number, got string \"x\"");
  CHECK(thrown([&] { (void)jf::vec3(j["a"]["b"], "cfg.json", "a.b"); }) ==
        "cfg.json: field 'a.b': expected an array of 3 numbers, got an array of 4");
  CHECK(thrown([&] { (void)jf::number(j["a"]["b"][2], "cfg.json", "a.b[2]", 0.0, 1.0); }) ==
        "cfg.json: field 'a.b[2]': expected a number in [0.0, 1.0], got number 2");
  CHECK(thrown([&] { (void)jf::integer(json(2.5), "cfg.json", "n"); }) ==
        "cfg.json: field 'n': expected an integer, got number 2.5");
  CHECK(thrown([&] { (void)jf::member(j, "cfg.json", "a", "c"); }) ==
        "cfg.json: field 'a.c': expected a value (missing key)");
  CHECK(thrown([&] { jf::only_keys(j["a"], "cfg.json", "a", {"c"}); }) ==
        "cfg.json: field 'a.b': expected no such field (unknown key)");
}

TEST_CASE("json_fields: vec3, fixed-size arrays and quaternions read in order") {
  const json j = json::parse(R"({"p": [1.5, -2, 3], "q": [0.5, 0.5, -0.5, 0.5], "d": [1, 2, 3, 4, 5]})");
  CHECK(jf::vec3(j["p"], "f", "p") == Eigen::Vector3d(1.5, -2.0, 3.0));
  const Eigen::Quaterniond q = jf::quaternion(j["q"], "f", "q");  // [w, x, y, z]
  CHECK(q.w() == 0.5);
  CHECK(q.x() == 0.5);
  CHECK(q.y() == -0.5);
  CHECK(q.z() == 0.5);
  CHECK(jf::numbers<5>(j["d"], "f", "d") == std::array<double, 5>{1, 2, 3, 4, 5});
  CHECK(jf::to_json(q) == j["q"]);
  CHECK(thrown([&] { (void)jf::vec3(j["p"], "f", "p", 0.0, 10.0); }) ==
        "f: field 'p[1]': expected a number in [0.0, 10.0], got number -2");
}

TEST_CASE("json_fields: the non-throwing flavour keeps the first message and returns fallbacks") {
  const json j = json::parse(R"({"t": "late", "omega": [0, null, 1], "n": 3})");
  std::string error;
  const jf::Source src("ticks.jsonl:7", error);
  CHECK(src.ok());
  CHECK(jf::number(j["n"], src, "n") == 3.0);
  CHECK(src.ok());
  CHECK(std::isnan(jf::number(j["t"], src, "t")));
  CHECK_FALSE(src.ok());
  const auto omega = jf::vec3(j["omega"], src, "omega");  // a second problem: not recorded over the first
  CHECK(std::isnan(omega.y()));
  CHECK(error == "ticks.jsonl:7: field 't': expected a number, got string \"late\"");
  CHECK(jf::member(j, src, "", "missing").is_null());
  CHECK(error == "ticks.jsonl:7: field 't': expected a number, got string \"late\"");

  std::string none;
  const jf::Source clean("", none);
  const auto w = jf::numbers_or_null<3>(j["omega"], clean, "omega");  // null: a non-finite value
  CHECK(std::isnan(w[1]));
  CHECK(w[2] == 1.0);
  CHECK(none.empty());
  (void)jf::boolean(j["n"], clean, "fused.valid");
  CHECK(none == "field 'fused.valid': expected a boolean, got number 3");  // no file: no "FILE: "
}

TEST_CASE("json_fields: one file loader, throwing or not, names the file") {
  const std::string dir = RACETICK_TEST_OUTPUT_DIR;
  std::ofstream(dir + "/jf_good.json") << R"({"x": 1})";
  std::ofstream(dir + "/jf_bad.json") << "{ not json";
  CHECK(jf::load_file(dir + "/jf_good.json")["x"] == 1);
  CHECK(thrown([&] {
          (void)jf::load_file(dir + "/jf_bad.json");
        }).rfind(dir + "/jf_bad.json: not valid JSON", 0) == 0);
  CHECK(thrown([&] { (void)jf::load_file(dir + "/jf_none.json"); }) ==
        dir + "/jf_none.json: cannot open file");
  std::string error;
  CHECK(jf::try_load_file(dir + "/jf_good.json", error).value()["x"] == 1);
  CHECK_FALSE(jf::try_load_file(dir + "/jf_bad.json", error));
  CHECK(error == dir + "/jf_bad.json: not valid JSON");
  CHECK_FALSE(jf::try_load_file(dir + "/jf_none.json", error));
  CHECK(error == dir + "/jf_none.json: cannot open file");
}
