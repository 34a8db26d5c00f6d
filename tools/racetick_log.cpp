// racetick_log: tools over a race-log run directory (ticks.jsonl, frames/, meta.json).
//   racetick_log validate <run> [--decode]        schema, gaps, dropouts, frames; exit 1 if invalid
//   racetick_log overlay <run> --out <dir>        overlay PNGs + MJPG .avi (bbox, corners, gate axes,
//                                                 state, command bars, latency)
//   racetick_log plots <run> --out <dir>          trajectory, state timeline, latency vs budget,
//                                                 command traces (matplotlib, tools/plot_run.py)
//   racetick_log replay <run> [--csv <file>]      replay the decision layer and diff the commands
//   racetick_log convert <run>                    turn spooled .ppm frames into .png (after a crash)
//   racetick_log export-dataset <run> --out <dir>  frames + labels in the Ultralytics YOLO pose layout
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "racetick/log/log_reader.hpp"
#include "racetick/log/replay.hpp"
#include "racetick/sim/gate_dataset.hpp"

namespace {

namespace fs = std::filesystem;
using racetick::RunLog;
using racetick::TickLine;

constexpr const char* usage_text = R"(racetick_log: tools for racetick race logs (run directories)

usage:
  racetick_log validate <run> [--decode]
      Validate meta.json and every line of ticks.jsonl against the schema; check that every
      referenced frame exists (--decode: and decodes); report seq gaps, frame_id gaps, dropout
      records and a torn last line. Exit 0 when valid, 1 when not.
  racetick_log overlay <run> --out <dir> [--png-every N] [--fps F]
      Draw detections (bbox, confidence), the target's corners, the gate axes (from the PnP pose),
      state, command bars and latency onto each logged frame (and a simulator's true corners as
      white crosses when the line has "truth"). Writes <dir>/overlay.avi (MJPG) and
      every Nth frame as <dir>/overlay_NNNNNN.png (default N = 10).
  racetick_log plots <run> --out <dir> [--python PATH] [--script PATH]
      Trajectory (top and side view, from telemetry.p_ned when logged), state timeline, per-stage
      latency histograms against the budgets, command traces. Runs tools/plot_run.py with
      /usr/bin/python3 (Debian's python3-matplotlib).
  racetick_log replay <run> [--tolerance T] [--csv FILE]
      Replay the decision layer (target hand-off, state machine, fixed behaviours, command guard)
      from the logged perception, fused estimate and raw controller output, with the configuration
      in meta.json, and diff the guarded commands and states. Exit 0 when identical, 3 when not.
      (A full-pipeline replay is a library call: racetick::replay(run_dir, race_tick).)
  racetick_log convert <run>
      Convert spooled raw frames (frames/*.ppm, left by a crash or an interrupted shutdown) to PNG.
  racetick_log export-dataset <run> --out <dir> [--split NAME] [--from truth|detections] [--every N]
      Write the run's frames as a labelled dataset in the Ultralytics YOLO pose layout (the layout of
      tools/gate_dataset and tools/train_gate_net): <dir>/images/<split>/<frame>.png,
      <dir>/labels/<split>/<frame>.txt (`0 cx cy w h` + TL TR BR BL `x y v`, normalised), data.yaml.
      --from truth (default): the simulator's truth on the line ("truth.gate": the gate to fly next,
      the only one the sim logs; corners in image order, v = 2 in the image, 0 outside, 1 when the
      gate is not fully visible). --from detections: every logged detection with corners (a host's
      own log; labels for a person to correct). Frames without a label are written with an empty
      label file only with --keep-empty. --every N: every Nth frame (default 1).
  racetick_log --help
)";

int fail(const std::string& msg) {
  std::cerr << "racetick_log: " << msg << "\n(see racetick_log --help)\n";
  return 2;
}

struct Args {
  std::vector<std::string> positional;
  std::string out, python = "/usr/bin/python3", script, csv;
  int png_every = 10;
  int every = 1;
  std::string split = "train", from = "truth";
  bool keep_empty = false;
  double fps = 0.0;
  double tolerance = 1e-9;
  bool decode = false;
};

bool parse(int argc, char** argv, Args& a, std::string& error) {
  for (int i = 2; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&](std::string& dst) {
      if (i + 1 >= argc) {
        error = s + " needs a value";
        return false;
      }
      dst = argv[++i];
      return true;
    };
    std::string v;
    if (s == "--out") {
      if (!value(a.out)) return false;
    } else if (s == "--python") {
      if (!value(a.python)) return false;
    } else if (s == "--script") {
      if (!value(a.script)) return false;
    } else if (s == "--csv") {
      if (!value(a.csv)) return false;
    } else if (s == "--png-every") {
      if (!value(v)) return false;
      a.png_every = std::atoi(v.c_str());
    } else if (s == "--fps") {
      if (!value(v)) return false;
      a.fps = std::atof(v.c_str());
    } else if (s == "--tolerance") {
      if (!value(v)) return false;
      a.tolerance = std::atof(v.c_str());
    } else if (s == "--split") {
      if (!value(a.split)) return false;
    } else if (s == "--from") {
      if (!value(a.from)) return false;
      if (a.from != "truth" && a.from != "detections") {
        error = "--from must be truth or detections";
        return false;
      }
    } else if (s == "--every") {
      if (!value(v)) return false;
      a.every = std::max(1, std::atoi(v.c_str()));
    } else if (s == "--keep-empty") {
      a.keep_empty = true;
    } else if (s == "--decode") {
      a.decode = true;
    } else if (!s.empty() && s[0] == '-') {
      error = "unknown option " + s;
      return false;
    } else {
      a.positional.push_back(s);
    }
  }
  return true;
}

// ---- validate ------------------------------------------------------------------------------

int cmd_validate(const Args& a) {
  const RunLog log = racetick::read_run(a.positional.at(0), racetick::ReadOptions{true, a.decode});
  std::cout << log.report();
  return log.ok() ? 0 : 1;
}

// ---- overlay -------------------------------------------------------------------------------

const cv::Scalar green(60, 220, 60), yellow(0, 220, 255), red(40, 40, 230), blue(230, 120, 30),
    white(255, 255, 255), black(0, 0, 0);

void text(cv::Mat& img, const std::string& s, cv::Point at, cv::Scalar colour, double scale = 0.45) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, black, 3, cv::LINE_AA);
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

// A horizontal bar centred at `centre` for a value in [-1, 1] (or [0, 1] when unsigned).
void bar(cv::Mat& img, const std::string& label, double v, cv::Point origin, int width, bool is_signed) {
  const int h = 10;
  cv::rectangle(img, cv::Rect(origin.x, origin.y, width, h), cv::Scalar(60, 60, 60), cv::FILLED);
  const double c = std::isfinite(v) ? std::clamp(v, is_signed ? -1.0 : 0.0, 1.0) : 0.0;
  const int x0 = is_signed ? origin.x + width / 2 : origin.x;
  const int x1 = is_signed ? x0 + static_cast<int>(c * width / 2.0) : origin.x + static_cast<int>(c * width);
  cv::rectangle(img, cv::Point(std::min(x0, x1), origin.y), cv::Point(std::max(x0, x1), origin.y + h), green,
                cv::FILLED);
  if (is_signed) cv::line(img, cv::Point(x0, origin.y - 2), cv::Point(x0, origin.y + h + 2), white, 1);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s %+.2f", label.c_str(), v);
  text(img, buf, cv::Point(origin.x + width + 6, origin.y + h), white, 0.4);
}

void draw_overlay(cv::Mat& img, const TickLine& t, const racetick::Camera& cam) {
  const nlohmann::json& j = t.json;
  const double w = img.cols, h = img.rows;
  const auto& dets = j["detections"];
  const int target = j.contains("target") && j["target"].is_number() ? j["target"].get<int>() : -1;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const auto& d = dets[i];
    const auto& b = d["bbox"];
    if (!b[0].is_number() || !b[1].is_number() || !b[2].is_number() || !b[3].is_number()) continue;
    const double cx = b[0].get<double>() * w, cy = b[1].get<double>() * h, bw = b[2].get<double>() * w,
                 bh = b[3].get<double>() * h;
    const bool is_target = static_cast<int>(i) == target;
    const cv::Scalar colour = is_target ? green : yellow;
    cv::rectangle(img, cv::Point(static_cast<int>(cx - bw / 2), static_cast<int>(cy - bh / 2)),
                  cv::Point(static_cast<int>(cx + bw / 2), static_cast<int>(cy + bh / 2)), colour,
                  is_target ? 2 : 1);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", d["conf"].is_number() ? d["conf"].get<double>() : 0.0);
    text(img, buf, cv::Point(static_cast<int>(cx - bw / 2), static_cast<int>(cy - bh / 2) - 4), colour, 0.4);
    const auto& kp = d["kp"];
    if (kp.size() == 8) {
      std::vector<cv::Point> pts;
      for (int k = 0; k < 4; ++k) {
        pts.emplace_back(static_cast<int>(kp[static_cast<std::size_t>(2 * k)].get<double>() * w),
                         static_cast<int>(kp[static_cast<std::size_t>(2 * k + 1)].get<double>() * h));
      }
      cv::polylines(img, pts, true, red, 1, cv::LINE_AA);
      const char* names[4] = {"TL", "TR", "BR", "BL"};
      for (int k = 0; k < 4; ++k) {
        cv::circle(img, pts[static_cast<std::size_t>(k)], 3, red, cv::FILLED, cv::LINE_AA);
        text(img, names[k], pts[static_cast<std::size_t>(k)] + cv::Point(4, -4), red, 0.35);
      }
    }
  }
  // Ground truth when a simulator logged it (racetick::sim "truth.gate"): the next gate's true
  // inner corners as white crosses, to compare with the detected corners (red).
  if (j.contains("truth") && j["truth"].is_object() && j["truth"].contains("gate")) {
    const auto& kp = j["truth"]["gate"]["kp_px"];
    if (kp.is_array() && kp.size() == 8) {
      for (std::size_t k = 0; k < 4; ++k) {
        if (!kp[2 * k].is_number() || !kp[2 * k + 1].is_number()) continue;
        const cv::Point p(static_cast<int>(kp[2 * k].get<double>()),
                          static_cast<int>(kp[2 * k + 1].get<double>()));
        cv::drawMarker(img, p, white, cv::MARKER_CROSS, 9, 1, cv::LINE_AA);
      }
    }
  }
  // Gate axes from the PnP pose: x red, y green, z (through the gate) blue, 0.75 m long.
  if (j.contains("pnp") && j["pnp"].is_object()) {
    const auto& p = j["pnp"]["p_cam_m"];
    const auto& q = j["pnp"]["q_cam_gate"];
    const Eigen::Vector3d o(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    const Eigen::Matrix3d R =
        Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>())
            .normalized()
            .toRotationMatrix();
    if (o.z() > 0.2) {
      const Eigen::Vector2d o_px = cam.project(o);
      const cv::Scalar colours[3] = {red, green, blue};
      for (int a = 0; a < 3; ++a) {
        const Eigen::Vector3d tip = o + 0.75 * R.col(a);
        if (tip.z() <= 0.05) continue;
        const Eigen::Vector2d tip_px = cam.project(tip);
        cv::arrowedLine(img, cv::Point(static_cast<int>(o_px.x()), static_cast<int>(o_px.y())),
                        cv::Point(static_cast<int>(tip_px.x()), static_cast<int>(tip_px.y())), colours[a], 2,
                        cv::LINE_AA, 0, 0.15);
      }
    }
  }
  // State, identity, range.
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s  seq %llu  frame %lld  t %.3f s  gates %d",
                j["state"].get<std::string>().c_str(), static_cast<unsigned long long>(t.seq.value_or(0)),
                static_cast<long long>(t.frame_id), t.t_s, j.value("gates_passed", 0));
  text(img, buf, cv::Point(8, 18), white, 0.5);
  if (j.contains("fused") && j["fused"].value("valid", false) && j["fused"]["range_m"].is_number()) {
    std::snprintf(buf, sizeof buf, "fused range %.2f m  closing %.2f m/s",
                  j["fused"]["range_m"].get<double>(),
                  j["fused"]["closing_mps"].is_number() ? j["fused"]["closing_mps"].get<double>() : 0.0);
    text(img, buf, cv::Point(8, 36), white, 0.45);
  }
  // Latency against the budgets (red when over).
  if (j.contains("latency_ms")) {
    int y = 18;
    for (std::size_t s = 0; s < racetick::stage_count; ++s) {
      const char* name = racetick::stage_names[s];
      if (!j["latency_ms"].contains(name) || !j["latency_ms"][name].is_number()) continue;
      const double ms = j["latency_ms"][name].get<double>();
      const double budget_ms = racetick::stage_budgets_s[s] * 1e3;
      std::snprintf(buf, sizeof buf, "%-10s %6.2f / %.1f ms", name, ms, budget_ms);
      text(img, buf, cv::Point(img.cols - 200, y), ms > budget_ms ? red : white, 0.38);
      y += 14;
    }
  }
  // Command bars.
  const auto& c = j["cmd"];
  auto num = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : 0.0; };
  const int x = 8, y0 = img.rows - 62;
  bar(img, "thr", num(c["throttle"]), cv::Point(x, y0), 120, false);
  bar(img, "roll", num(c["roll"]), cv::Point(x, y0 + 14), 120, true);
  bar(img, "pitch", num(c["pitch"]), cv::Point(x, y0 + 28), 120, true);
  bar(img, "yaw", num(c["yaw"]), cv::Point(x, y0 + 42), 120, true);
}

int cmd_overlay(const Args& a) {
  if (a.out.empty()) return fail("overlay needs --out <dir>");
  const RunLog log = racetick::read_run(a.positional.at(0), racetick::ReadOptions{true, false});
  if (!log.errors.empty()) std::cerr << log.report();
  racetick::Camera cam;
  if (log.meta.is_object() && log.meta.contains("camera"))
    cam = racetick::camera_from_json(log.meta["camera"]);
  fs::create_directories(a.out);
  const double fps = a.fps > 0 ? a.fps : (cam.rate_hz > 0 ? cam.rate_hz : 30.0);
  cv::VideoWriter video;
  const fs::path video_path = fs::path(a.out) / "overlay.avi";
  std::size_t frames = 0, pngs = 0, missing = 0;
  for (const TickLine& t : log.ticks) {
    cv::Mat img;
    if (!t.frame.empty()) img = cv::imread(log.frame_path(t).string(), cv::IMREAD_COLOR);
    if (img.empty()) {
      // No frame was logged (or it is gone): draw the tick on grey so the video keeps its timing.
      img = cv::Mat(cam.intrinsics.height_px, cam.intrinsics.width_px, CV_8UC3, cv::Scalar(70, 70, 70));
      text(img, "no frame: " + (t.frame_error.empty() ? std::string("missing") : t.frame_error),
           cv::Point(8, img.rows / 2), red, 0.6);
      ++missing;
    }
    draw_overlay(img, t, cam);
    if (!video.isOpened()) {
      video.open(video_path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps, img.size());
      if (!video.isOpened()) return fail("cannot open " + video_path.string() + " for writing (MJPG)");
    }
    if (img.size() != cv::Size(static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                               static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT))) &&
        video.get(cv::CAP_PROP_FRAME_WIDTH) > 0) {
      cv::resize(img, img,
                 cv::Size(static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH)),
                          static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT))));
    }
    video.write(img);
    ++frames;
    if (a.png_every > 0 && (frames - 1) % static_cast<std::size_t>(a.png_every) == 0) {
      const fs::path png =
          fs::path(a.out) / ("overlay_" + racetick::frame_stem(t.frame_id, t.seq.value_or(0)) + ".png");
      cv::imwrite(png.string(), img);
      ++pngs;
    }
  }
  video.release();
  std::cout << "overlay: " << frames << " ticks -> " << video_path.string() << " (" << fps << " fps, MJPG), "
            << pngs << " PNGs in " << a.out << ", " << missing << " ticks without a frame\n";
  return frames > 0 ? 0 : 1;
}

// ---- plots ---------------------------------------------------------------------------------

int cmd_plots(const Args& a) {
  if (a.out.empty()) return fail("plots needs --out <dir>");
  std::string script = a.script;
  if (script.empty()) {
    const char* env = std::getenv("RACETICK_PLOT_SCRIPT");
    script = env ? env : std::string(RACETICK_SOURCE_DIR) + "/tools/plot_run.py";
  }
  if (!fs::exists(script)) return fail("plot script " + script + " not found (use --script)");
  if (!fs::exists(a.python)) {
    return fail(a.python +
                " not found: install Debian's python3-matplotlib (apt-get install python3-matplotlib)");
  }
  const std::string run = a.positional.at(0);
  std::vector<std::string> argv_s{a.python, script, run, "--out", a.out};
  std::vector<char*> argv;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return fail("fork failed");
  if (pid == 0) {
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    return fail("plot script failed (exit " + std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                ")");
  }
  return 0;
}

// ---- replay --------------------------------------------------------------------------------

int cmd_replay(const Args& a) {
  const RunLog log = racetick::read_run(a.positional.at(0), racetick::ReadOptions{false, false});
  if (!log.ok()) {
    std::cerr << log.report();
    return 1;
  }
  racetick::ReplayOptions opt;
  opt.tolerance = a.tolerance;
  const racetick::ReplayResult r = racetick::replay_decisions(log, opt);
  std::cout
      << "pipeline: decisions (logged perception + fused estimate + raw controller output; state machine, "
         "behaviours and guard re-run)\n"
      << r.summary() << "\n";
  if (!a.csv.empty()) {
    std::ofstream csv(a.csv);
    csv << "line,seq,frame_id,logged_state,replayed_state,logged_throttle,replayed_throttle,logged_roll,"
           "replayed_roll,"
           "logged_pitch,replayed_pitch,logged_yaw,replayed_yaw,max_abs_diff\n";
    csv.precision(17);
    for (const auto& l : r.lines) {
      csv << l.line << ',' << l.seq << ',' << l.frame_id << ',' << racetick::to_string(l.logged_state) << ','
          << racetick::to_string(l.replayed_state) << ',' << l.logged.throttle << ',' << l.replayed.throttle
          << ',' << l.logged.roll << ',' << l.replayed.roll << ',' << l.logged.pitch << ','
          << l.replayed.pitch << ',' << l.logged.yaw << ',' << l.replayed.yaw << ',' << l.max_abs_diff()
          << '\n';
    }
    std::cout << "per-line diffs: " << a.csv << "\n";
  }
  return r.identical() ? 0 : 3;
}

// ---- convert -------------------------------------------------------------------------------

int cmd_convert(const Args& a) {
  const fs::path frames = fs::path(a.positional.at(0)) / racetick::frames_dir_name;
  if (!fs::is_directory(frames)) return fail(frames.string() + " is not a directory");
  std::size_t converted = 0, failed = 0;
  const racetick::PngConfig png;
  for (const auto& e : fs::directory_iterator(frames)) {
    if (e.path().extension() != ".ppm") continue;
    const cv::Mat img = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
    std::vector<uchar> bytes;
    if (!img.empty() && cv::imencode(".png", img, bytes, png.params()) &&
        racetick::write_file_atomic(frames, e.path().stem().string() + ".png", bytes.data(), bytes.size(),
                                    true)) {
      fs::remove(e.path());
      ++converted;
    } else {
      ++failed;
    }
  }
  std::cout << "convert: " << converted << " spooled frames converted to PNG, " << failed << " failed\n";
  return failed == 0 ? 0 : 1;
}

}  // namespace

// ---- export-dataset ------------------------------------------------------------------------

// One label line from a normalised box and four corners (pixels) with visibilities.
std::string label_line(const nlohmann::json& box, const std::array<Eigen::Vector2d, 4>& px,
                       const std::array<int, 4>& v, double w, double h) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "0 %.6f %.6f %.6f %.6f", box[0].get<double>(), box[1].get<double>(),
                box[2].get<double>(), box[3].get<double>());
  std::string line = buf;
  for (std::size_t k = 0; k < 4; ++k) {
    std::snprintf(buf, sizeof buf, " %.6f %.6f %d", px[k].x() / w, px[k].y() / h, v[k]);
    line += buf;
  }
  return line;
}

bool is_box(const nlohmann::json& b) {
  return b.is_array() && b.size() == 4 && b[0].is_number() && b[1].is_number() && b[2].is_number() &&
         b[3].is_number();
}

// The labels of one tick line (see the usage text).
std::vector<std::string> labels_of(const nlohmann::json& j, const Args& a, double w, double h) {
  std::vector<std::string> out;
  if (a.from == "truth") {
    if (!j.contains("truth") || !j["truth"].is_object() || !j["truth"].contains("gate")) return out;
    const auto& g = j["truth"]["gate"];
    const auto& kp = g["kp_px"];
    if (!is_box(g["bbox"]) || !kp.is_array() || kp.size() != 8) return out;
    std::array<Eigen::Vector2d, 4> px;
    for (std::size_t k = 0; k < 4; ++k)
      px[k] = Eigen::Vector2d(kp[2 * k].get<double>(), kp[2 * k + 1].get<double>());
    // The sim logs the gate frame's corners; the labels are the image's (mirrored from the back).
    if (!racetick::sim::clockwise_on_screen(px)) px = {px[1], px[0], px[3], px[2]};
    const bool full = g.value("fully_visible", false);
    std::array<int, 4> v{};
    for (std::size_t k = 0; k < 4; ++k) {
      const bool in = px[k].x() >= 0 && px[k].y() >= 0 && px[k].x() < w && px[k].y() < h;
      v[k] = in ? (full ? 2 : 1) : 0;
    }
    out.push_back(label_line(g["bbox"], px, v, w, h));
    return out;
  }
  if (!j.contains("detections") || !j["detections"].is_array()) return out;
  for (const auto& d : j["detections"]) {
    const auto& kp = d["kp"];
    if (!is_box(d["bbox"]) || !kp.is_array() || kp.size() != 8) continue;
    std::array<Eigen::Vector2d, 4> px;
    for (std::size_t k = 0; k < 4; ++k)
      px[k] = Eigen::Vector2d(kp[2 * k].get<double>() * w, kp[2 * k + 1].get<double>() * h);
    out.push_back(label_line(d["bbox"], px, {2, 2, 2, 2}, w, h));
  }
  return out;
}

int cmd_export_dataset(const Args& a) {
  if (a.out.empty()) return fail("export-dataset needs --out <dir>");
  const RunLog log = racetick::read_run(a.positional.at(0), racetick::ReadOptions{true, false});
  const fs::path out(a.out);
  fs::create_directories(out / "images" / a.split);
  fs::create_directories(out / "labels" / a.split);
  std::ofstream(out / "data.yaml")
      << "# exported by racetick_log export-dataset from " << fs::absolute(log.run_dir).string()
      << "\npath: " << fs::absolute(out).string()
      << "\ntrain: images/train\nval: images/val\ntest: images/test\n"
      << "kpt_shape: [4, 3]  # inner corners TL TR BR BL as the image shows them\n"
      << "flip_idx: [1, 0, 3, 2]\nnames:\n  0: gate\n";
  int frames = 0, labels = 0, k = 0;
  for (const TickLine& t : log.ticks) {
    if (t.frame.empty() || k++ % a.every != 0) continue;
    const fs::path src = log.frame_path(t);
    const cv::Mat img = cv::imread(src.string(), cv::IMREAD_COLOR);
    if (img.empty()) continue;
    const std::vector<std::string> lines = labels_of(t.json, a, img.cols, img.rows);
    if (lines.empty() && !a.keep_empty) continue;
    const std::string stem = src.stem().string();
    fs::copy_file(src, out / "images" / a.split / src.filename(), fs::copy_options::overwrite_existing);
    std::ofstream lab(out / "labels" / a.split / (stem + ".txt"));
    for (const std::string& l : lines) lab << l << "\n";
    ++frames;
    labels += static_cast<int>(lines.size());
  }
  std::printf("export-dataset: %d frames, %d labels (from %s) -> %s\n", frames, labels, a.from.c_str(),
              fs::absolute(out).string().c_str());
  return frames > 0 ? 0 : 1;
}

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h" ||
      std::string(argv[1]) == "help") {
    std::cout << usage_text;
    return argc < 2 ? 2 : 0;
  }
  const std::string sub = argv[1];
  Args a;
  std::string error;
  if (!parse(argc, argv, a, error)) return fail(error);
  if (a.positional.size() != 1) return fail(sub + " needs exactly one run directory");
  try {
    if (sub == "validate") return cmd_validate(a);
    if (sub == "overlay") return cmd_overlay(a);
    if (sub == "plots") return cmd_plots(a);
    if (sub == "replay") return cmd_replay(a);
    if (sub == "convert") return cmd_convert(a);
    if (sub == "export-dataset") return cmd_export_dataset(a);
  } catch (const std::exception& e) {
    std::cerr << "racetick_log " << sub << ": " << e.what() << "\n";
    return 1;
  }
  return fail("unknown subcommand '" + sub + "'");
}
