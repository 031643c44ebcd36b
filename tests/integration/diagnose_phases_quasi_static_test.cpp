// Holds and unloading branches through real solver runs, synth and diagnose:
//   (a) `tetragel synth --truth campaign` replays a cyclic run's own unloading branch and a
//       relaxation run's own hold (not the simulator's assumed shapes): compared with the
//       campaign it came from, nothing is located, and the recorded residual strain is the
//       solver's (~0.27 of 0.30 on this plastic bead, where the assumed shape gives 0.09);
//   (b) `diagnose --quasi-static` compares one accelerated model's unloading branch and hold
//       with every recorded rate's (the hold stretched to the recordings' clock), and refuses a
//       hold when the model's own holds relax (Maxwell bonds: not rate-independent); a campaign
//       at the recorded rates it compares rate by rate;
//   (c) synth refuses what would mix a replayed branch with an assumed one or outrun it;
//   and one model campaign per protocol (--campaign repeated) for a set with both protocols.
// One TEST: the solver runs (13 small beads) are shared by every check.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using test::Exit;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";

struct Dir {
  fs::path path;
  Exit run(std::vector<std::string> argv) const { return test::run_in(path, std::move(argv)); }
  Exit tetragel(std::vector<std::string> args) const {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.insert(args.end(), {"--db", (path / "t.db").string()});
    return run(args);
  }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
  }
};

// A small coarse bead campaign: an ensemble at 100 mm/s, or real rates 10 and 20 mm/s run at
// 100 mm/s by rate-time similarity with beads of their own.
std::string campaign(const std::string& name, const std::string& protocol, bool sweep,
                     const std::string& extra = "") {
  std::string run = R"({"preset": "small", "lambda": 2, "diameter_ratio": 0.6, "protocol": )" +
                    protocol + extra + "}";
  if (!sweep)
    return R"({"name": ")" + name + R"(", "kind": "ensemble", "run": )" + run +
           R"(, "seeds": {"count": 2, "first": 1}})";
  return R"({"name": ")" + name + R"(", "kind": "rate_sweep", "run": )" + run +
         R"(, "rates_mm_s": [10, 20], "simulated_rate_mm_s": 100,
             "seeds": {"count": 2, "first": 101, "distinct_per_rate": true}})";
}

std::vector<std::string> synth_args(const std::string& campaign, const std::string& out,
                                    const std::string& protocol,
                                    const std::string& target_strain = "0.3") {
  return {(kBin / "tetragel").string(), "synth", "--truth", "campaign", "--campaign", campaign,
          "--out", out, "--protocol", protocol, "--target-strain", target_strain, "--replicates",
          "2", "--seed", "5",
          // The small bead's mN forces: a fine load cell; no ringing (its 20 Hz would be a
          // drift over these 20 ms holds).
          "--sample-rate", "50000", "--start-height", "1.4", "--force-resolution", "0.0001",
          "--force-offset-sd", "0.0002", "--force-noise", "0.00003", "--ringing", "0"};
}

Json diagnose(const Dir& dir, const std::string& campaign, const std::string& recordings,
              bool quasi_static) {
  std::vector<std::string> args{"diagnose", "--campaign", campaign, "--recordings",
                                recordings, "--format",   "json"};
  if (quasi_static) args.push_back("--quasi-static");
  const Exit e = dir.tetragel(args);
  EXPECT_EQ(e.code, 0) << e.out << e.err;
  return e.code == 0 ? Json::parse(e.out) : Json::object();
}

const Json& metric(const Json& group, const std::string& name) {
  for (const Json& m : group.at("metrics")) {
    if (m.at("metric") == name) return m;
  }
  throw std::out_of_range(name);
}

bool any_note(const Json& group, const std::string& text) {
  for (const Json& n : group.at("notes")) {
    if (n.get<std::string>().find(text) != std::string::npos) return true;
  }
  return false;
}

// The rates of a diagnosis's phase groups, in order.
std::vector<double> group_rates(const Json& j) {
  std::vector<double> rates;
  for (const Json& g : j.at("phase_groups")) rates.push_back(g.at("rate").get<double>());
  std::sort(rates.begin(), rates.end());
  return rates;
}

TEST(DiagnosePhasesQuasiStatic, ReplayedBranchesAndOneAcceleratedModelForEveryRate) {
  Dir dir{fs::temp_directory_path() / ("tetragel_phases_qs_" + std::to_string(::getpid()))};
  fs::remove_all(dir.path);
  fs::create_directories(dir.path);
  const std::string cyclic = R"({"kind": "cyclic", "target_strain": 0.3)";
  const std::string relax = R"({"kind": "relaxation", "target_strain": 0.3)";
  dir.write("model-cycle.json", campaign("model-cycle", cyclic + R"(, "rate_mm_s": 100})", false));
  dir.write("truth-cycle.json", campaign("truth-cycle", cyclic + "}", true));
  dir.write("model-hold.json",
            campaign("model-hold", relax + R"(, "rate_mm_s": 100, "hold_time_s": 0.002})", false));
  dir.write("truth-hold.json", campaign("truth-hold", relax + R"(, "hold_time_s": 0.02})", true));
  // Maxwell bonds (ratio 10, tau 1 ms): holds that relax by tens of per cent.
  dir.write("model-maxwell.json",
            R"({"name": "model-maxwell", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "relaxation", "target_strain": 0.3, "rate_mm_s": 100,
                       "hold_time_s": 0.004},
          "mechanisms": {"maxwell": {"stiffness_ratio": 10, "relaxation_time_s": 0.001}}},
  "seeds": {"count": 1, "first": 1}})");
  for (const char* c :
       {"model-cycle", "truth-cycle", "model-hold", "truth-hold", "model-maxwell"}) {
    const Exit e =
        dir.tetragel({"run", (dir.path / (std::string(c) + ".json")).string(), "--quiet"});
    ASSERT_EQ(e.code, 0) << c << "\n" << e.out << e.err;
  }
  const std::string db = (dir.path / "t.db").string();
  for (const auto& [truth, out, protocol, hold] :
       std::vector<std::tuple<std::string, std::string, std::string, std::string>>{
           {"truth-cycle", "rec-cycle", "cyclic", ""},
           {"truth-hold", "rec-hold", "relaxation", "0.02"}}) {
    std::vector<std::string> argv = synth_args(truth, (dir.path / out).string(), protocol);
    if (!hold.empty()) argv.insert(argv.end(), {"--hold-time", hold});
    argv.insert(argv.end(), {"--db", db});
    Exit e = dir.run(argv);
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    e = dir.tetragel({"recordings", "import", (dir.path / out).string(), "--name", out});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
  }
  const Json manifest = Json::parse(test::read_text(dir.path / "rec-cycle" / "manifest.json"));
  EXPECT_NE(manifest.dump().find("the realisation's own (/series phase 2)"), std::string::npos);

  // (a) The cyclic truth against its own recordings: the same unloading, the solver's residual
  // strain.
  Json j = diagnose(dir, "truth-cycle", "rec-cycle", false);
  ASSERT_EQ(j.at("phase_groups").size(), 2u) << j.dump();
  for (const Json& g : j.at("phase_groups")) {
    EXPECT_EQ(g.at("phase"), "unloading");
    const Json& residual = metric(g, "residual_strain");
    EXPECT_GT(residual.at("recorded").at("mean").get<double>(), 0.2) << residual.dump();
    EXPECT_NEAR(residual.at("recorded").at("mean").get<double>(),
                residual.at("simulated").at("mean").get<double>(), 0.03)
        << residual.dump();
    for (const Json& m : g.at("metrics")) EXPECT_FALSE(m.at("significant").get<bool>()) << m;
  }
  EXPECT_TRUE(j.at("located").empty()) << j.at("located").dump();
  j = diagnose(dir, "truth-hold", "rec-hold", false);
  ASSERT_EQ(j.at("phase_groups").size(), 2u) << j.dump();
  EXPECT_TRUE(j.at("located").empty()) << j.at("located").dump();
  // The same under --quasi-static: a campaign at the recorded rates is compared rate by rate,
  // each hold at its own rate and not stretched (refused as a usage error until 2026-12-24).
  j = diagnose(dir, "truth-hold", "rec-hold", true);
  ASSERT_EQ(j.at("phase_groups").size(), 2u) << j.dump();
  for (const Json& g : j.at("phase_groups"))
    EXPECT_FALSE(any_note(g, "stretched to the recordings'")) << g.at("notes");
  EXPECT_EQ(group_rates(j), (std::vector<double>{10.0, 20.0}));
  EXPECT_TRUE(j.at("located").empty()) << j.at("located").dump();

  // (b) One model at 100 mm/s for both recorded rates, unloading and hold.
  j = diagnose(dir, "model-cycle", "rec-cycle", true);
  ASSERT_EQ(j.at("phase_groups").size(), 2u) << j.dump();
  for (const Json& g : j.at("phase_groups"))
    EXPECT_TRUE(any_note(g, "stands for this rate's")) << g.at("notes");
  EXPECT_EQ(group_rates(j), (std::vector<double>{10.0, 20.0}));
  EXPECT_TRUE(j.at("located").empty()) << j.at("located").dump();
  j = diagnose(dir, "model-hold", "rec-hold", true);
  ASSERT_EQ(j.at("phase_groups").size(), 2u) << j.dump();
  for (const Json& g : j.at("phase_groups")) {
    EXPECT_EQ(g.at("phase"), "hold");
    EXPECT_TRUE(any_note(g, "stretched to the recordings'")) << g.at("notes");
    // Compared over the recordings' 20 ms, not the model's own 2 ms.
    EXPECT_GT(g.at("window").at(1).get<double>(), 0.015) << g.at("window");
    EXPECT_TRUE(metric(g, "final_ratio").at("compared").get<bool>());
  }
  // (Not asserted: that nothing is located. The model's and the recordings' beads differ, two
  // a side, and at 100 mm/s a small bead settles by 3-36 % in the first simulated millisecond
  // after the wall stops; two beads do not pin that scatter down.)
  // A model whose holds relax is not rate-independent on hold: not compared, and says why.
  j = diagnose(dir, "model-maxwell", "rec-hold", true);
  EXPECT_TRUE(j.at("phase_groups").empty()) << j.at("phase_groups").dump();
  std::size_t refused = 0;
  for (const Json& n : j.at("not_compared")) {
    if (n.at("phase") == "hold" &&
        n.at("note").get<std::string>().find("not rate-independent on hold") != std::string::npos)
      ++refused;
  }
  EXPECT_EQ(refused, 2u) << j.at("not_compared").dump();

  // One model campaign per protocol, one recording set with both protocols: every protocol and
  // rate compared once, nothing listed as "in the recordings only".
  {
    Json merged = Json::parse(test::read_text(dir.path / "rec-cycle" / "manifest.json"));
    merged["recordings"] = Json::array();
    fs::create_directories(dir.path / "both");
    for (const char* part : {"rec-cycle", "rec-hold"}) {
      const Json m = Json::parse(test::read_text(dir.path / part / "manifest.json"));
      for (Json entry : m.at("recordings")) {
        entry["protocol"] = m.at("defaults").at("protocol");
        entry["replicate"] = std::string(part) + "-" + entry.at("replicate").get<std::string>();
        fs::copy_file(dir.path / part / entry.at("file").get<std::string>(),
                      dir.path / "both" / entry.at("file").get<std::string>());
        merged["recordings"].push_back(entry);
      }
    }
    merged["defaults"].erase("protocol");
    std::ofstream(dir.path / "both" / "manifest.json") << merged.dump(1);
    Exit e = dir.tetragel({"recordings", "import", (dir.path / "both").string(), "--name", "both"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    const fs::path report = dir.path / "both-report";
    e = dir.tetragel({"diagnose", "--campaign", "model-cycle", "--campaign", "model-hold",
                      "--recordings", "both", "--quasi-static", "--format", "json", "--report",
                      report.string()});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    j = Json::parse(e.out);
    // The overlays draw the holds too: F(t)/F(t0) of each side's tests on 40 bins in ln t over
    // the compared hold, each test normalised by its analysis's F(t0): so the last bin's mean is
    // that side's F(t_c)/F(t0), the final ratio Locate compares, within the noise of a bin.
    const Json overlays = Json::parse(test::read_text(report / "overlays.json"));
    ASSERT_TRUE(fs::exists(report / "overlays.png"));
    std::size_t holds = 0;
    for (const Json& g : j.at("phase_groups")) holds += g.at("phase") == "hold";
    ASSERT_EQ(overlays.at("holds").size(), holds);
    ASSERT_GT(holds, 0u);
    for (const Json& h : overlays.at("holds")) {
      SCOPED_TRACE(h.dump());
      const Json& curve = h.at("curve");
      ASSERT_EQ(curve.size(), 40u);
      EXPECT_NEAR(curve.back().at("time_s").get<double>() / h.at("duration_s").get<double>(), 1.0,
                  0.1);
      for (const char* side : {"simulated", "recorded"}) {
        std::size_t filled = 0;
        for (const Json& p : curve) {
          if (p.at(side).is_null()) continue;
          ++filled;
          EXPECT_LE(p.at(std::string(side) + "_min").get<double>(), p.at(side).get<double>());
          EXPECT_GE(p.at(std::string(side) + "_max").get<double>(), p.at(side).get<double>());
        }
        EXPECT_GT(filled, 10u) << side;
        ASSERT_FALSE(curve.back().at(side).is_null()) << side;
        EXPECT_NEAR(curve.back().at(side).get<double>(), h.at("final_ratio").at(side).get<double>(),
                    0.03)
            << side;
      }
    }
    // And the loops: F / F_peak of both branches on strain bins of 0.01 for each side's tests
    // (the two sides are beads of their own: their loops differ as the beads' curves do). Each
    // side's loading reaches its peak, and its unloading falls below its loading (the
    // hysteresis); nothing is left unscored by Name (the recordings replay the model's
    // unloading: the same residual strain).
    std::size_t cycles = 0;
    for (const Json& g : j.at("phase_groups")) cycles += g.at("phase") == "unloading";
    ASSERT_EQ(overlays.at("cycles").size(), cycles);
    ASSERT_GT(cycles, 0u);
    for (const Json& c : overlays.at("cycles")) {
      SCOPED_TRACE(c.dump());
      const Json& curve = c.at("curve");
      ASSERT_EQ(curve.size(), 60u);
      ASSERT_FALSE(c.at("loss_ratio").is_null());
      for (const std::string side : {"simulated", "recorded"}) {
        double top = 0.0;
        std::size_t below = 0;
        for (const Json& p : curve) {
          const Json &up = p.at(side + "_loading"), &down = p.at(side + "_unloading");
          if (!up.is_null()) top = std::max(top, up.get<double>());
          if (!up.is_null() && !down.is_null() && down.get<double>() < up.get<double>()) ++below;
        }
        EXPECT_LE(top, 1.0 + 1e-9) << side;
        EXPECT_GT(top, 0.7) << side;
        EXPECT_GE(below, 1u) << side;
      }
    }
    for (const Json& note : j.at("name_rule").at("notes"))
      EXPECT_EQ(note.get<std::string>().find("not scored by Name"), std::string::npos) << note;
    EXPECT_EQ(j.at("campaign"), "model-cycle, model-hold");
    EXPECT_EQ(j.at("groups").size(), 4u);
    EXPECT_EQ(j.at("phase_groups").size(), 4u);
    EXPECT_TRUE(j.at("not_compared").empty()) << j.at("not_compared").dump();
    // Name sees both protocols' loading branches: 2 rates x 2 protocols.
    EXPECT_TRUE(j.at("named").get<bool>()) << j.at("naming");
    EXPECT_EQ(j.at("name_rule").at("cells"), 4) << j.at("name_rule").dump();
    e = dir.tetragel({"diagnose", "--campaign", "model-hold", "--campaign", "model-hold",
                      "--recordings", "both"});
    EXPECT_EQ(e.code, 2) << e.out << e.err;
    EXPECT_NE(e.err.find("given twice"), std::string::npos) << e.err;
    // Two campaigns of one protocol and size (here two models: one with a mechanism): the same
    // recordings would be compared twice, by two models in one diagnosis.
    e = dir.tetragel({"diagnose", "--campaign", "model-hold", "--campaign", "model-maxwell",
                      "--recordings", "rec-hold", "--quasi-static"});
    EXPECT_EQ(e.code, 2) << e.out << e.err;
    EXPECT_NE(e.err.find("both compare the relaxation recordings"), std::string::npos) << e.err;
  }

  // (c) Refusals, each naming the rule, nothing written.
  const auto refused_synth = [&](std::vector<std::string> argv, const std::string& message) {
    argv.insert(argv.end(), {"--db", db});
    const Exit e = dir.run(argv);
    EXPECT_EQ(e.code, 2) << e.out << e.err;
    EXPECT_NE(e.err.find(message), std::string::npos) << e.err;
  };
  const auto bad = [&](const char* name) { return (dir.path / name).string(); };
  std::vector<std::string> argv = synth_args("truth-cycle", bad("bad1"), "relaxation");
  argv.insert(argv.end(), {"--hold-time", "0.02"});
  refused_synth(argv, "a relaxation test needs");
  refused_synth(synth_args("truth-hold", bad("bad4"), "cyclic"), "a cyclic test needs");
  argv = synth_args("truth-hold", bad("bad2"), "relaxation");
  argv.insert(argv.end(), {"--hold-time", "0.05"});
  refused_synth(argv, "longer than the truth's own hold");
  refused_synth(synth_args("truth-cycle", bad("bad3"), "cyclic", "0.295"),
                "the truth's runs turned at strain");
  for (const char* name : {"bad1", "bad2", "bad3", "bad4"}) {
    EXPECT_FALSE(fs::exists(dir.path / name / "manifest.json")) << name;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir.path);
}

}  // namespace
}  // namespace tetragel
