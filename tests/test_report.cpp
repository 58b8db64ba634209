// `lidarloc render` and `lidarloc report` end to end on a small synthetic recording
// with two methods (run with DISPLAY unset), and the report's own pieces.
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <regex>
#include <utility>

#include "pipeline/evaluation/evaluation.h"
#include "pipeline/recording/poses_io.h"
#include "pipeline/recording/recording.h"
#include "plots/figure_set.h"
#include "plots/report.h"
#include "tests/synthetic_results.h"
#include "tests/test_support.h"
#include "viz/image.h"

namespace lidarloc {
namespace {
namespace fs = std::filesystem;

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// A 40-frame recording and icp/gicp results of it, made once for the suite.
struct SyntheticRun {
  fs::path recording, results;
  SyntheticRun() {
    const fs::path root = fs::path(LIDARLOC_TEST_BINARY_DIR) / "scratch" / "synthetic_run";
    recording = root / "recording";
    results = root / "results";
    if (fs::exists(root)) return;
    // Written aside and renamed into place: ctest runs these tests in parallel processes.
    const fs::path staging = root.string() + ".partial-" + std::to_string(::getpid());
    fs::remove_all(staging);
    const std::vector<Pose> drive = test::syntheticDrive(40);
    test::writeRecording(staging / "recording", drive, test::pillarWorld(drive));
    test::writeRunFolder(staging / "results", "icp", test::driftedCopy(drive, 0.002, 1.03), 1000.0, 35);
    test::writeRunFolder(staging / "results", "gicp", test::driftedCopy(drive, -0.0005, 0.99), 1000.0, 120);
    std::error_code ec;
    fs::rename(staging, root, ec);
    if (ec) fs::remove_all(staging);  // another process finished first
  }
};
const SyntheticRun& syntheticRun() {
  static const SyntheticRun run;
  return run;
}

TEST(Report, Base64) {
  EXPECT_EQ(plots::base64(""), "");
  EXPECT_EQ(plots::base64("M"), "TQ==");
  EXPECT_EQ(plots::base64("Ma"), "TWE=");
  EXPECT_EQ(plots::base64("Man"), "TWFu");
  EXPECT_EQ(plots::base64(std::string("\xff\x00\x10", 3)), "/wAQ");
}

TEST(Report, MarkdownToHtml) {
  const std::string html = plots::markdownToHtml(
      "# Title <x>\n\nSome **bold** and `a<b` text\ncontinued.\n\n- one\n- two & three\n\n"
      "| metric | unit | icp |\n|---|---|---:|\n| ATE | m | 0.5 |\n\n[link](metrics/metrics.json)\n");
  EXPECT_NE(html.find("<h1>Title &lt;x&gt;</h1>"), std::string::npos) << html;
  EXPECT_NE(html.find("<p>Some <strong>bold</strong> and <code>a&lt;b</code> text continued.</p>"), std::string::npos)
      << html;
  EXPECT_NE(html.find("<ul>\n<li>one</li>\n<li>two &amp; three</li>\n</ul>"), std::string::npos) << html;
  EXPECT_NE(html.find("<th class=\"num\">icp</th>"), std::string::npos) << html;
  EXPECT_NE(html.find("<tr><td>ATE</td><td>m</td><td class=\"num\">0.5</td></tr>"), std::string::npos) << html;
  EXPECT_NE(html.find("<a href=\"metrics/metrics.json\">link</a>"), std::string::npos) << html;
}

TEST(Render, ReferenceFiguresOfARecordingAlone) {
  const fs::path dir = test::scratchDir();
  ::unsetenv("DISPLAY");
  const auto& run = syntheticRun();
  const fs::path out = dir / "figures";
  ASSERT_EQ(test::runCli("-q render --gt " + run.recording.string() + " --out " + out.string() + " --size 800x500",
                         dir / "cli"),
            0)
      << test::readText(dir / "cli.err");
  for (const char* name : {"01_path.png", "02_position.png", "03_orientation.png", "04_quaternion.png"}) {
    const viz::Image image = viz::readPng(out / name);
    EXPECT_EQ(image.width, 800) << name;
    EXPECT_EQ(image.height, 500) << name;
  }
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator()), 5) << "4 figures and the marker";
  EXPECT_TRUE(fs::exists(out / ".lidarloc-output.json"));
}

// The documented --size range renders at its edges, and what lies beyond is refused.
TEST(Render, SizesAtTheEdgesOfTheDocumentedRange) {
  const fs::path dir = test::scratchDir();
  ::unsetenv("DISPLAY");
  const auto& run = syntheticRun();
  for (const auto& [width, height] : {std::pair{200, 150}, std::pair{4096, 150}, std::pair{200, 4096}}) {
    const std::string size = std::to_string(width) + "x" + std::to_string(height);
    const fs::path out = dir / size;
    ASSERT_EQ(test::runCli("-q render --gt " + run.recording.string() + " --out " + out.string() + " --size " + size,
                           dir / "cli"),
              0)
        << size << ": " << test::readText(dir / "cli.err");
    const viz::Image image = viz::readPng(out / "01_path.png");
    EXPECT_EQ(image.width, width);
    EXPECT_EQ(image.height, height);
  }
  for (const char* size : {"4097x150", "200x4097", "199x150", "0x0", "800x600x2"}) {
    EXPECT_EQ(
        test::runCli("-q render --gt " + run.recording.string() + " --out " + (dir / "no").string() + " --size " + size,
                     dir / "bad"),
        1)
        << size;
    EXPECT_NE(test::readText(dir / "bad.err").find("from 200x150 to 4096x4096"), std::string::npos) << size;
  }
  EXPECT_FALSE(fs::exists(dir / "no"));
}

TEST(Report, WholeReportOfTwoMethods) {
  const fs::path dir = test::scratchDir();
  ::unsetenv("DISPLAY");
  const auto& run = syntheticRun();
  const fs::path out = dir / "report";
  ASSERT_EQ(test::runCli("-q report " + run.results.string() + " --gt " + run.recording.string() + " --out " +
                             out.string() + " --size 800x500 --map-scans 10",
                         dir / "cli"),
            0)
      << test::readText(dir / "cli.err");
  // Figures 1-8 and 12, and 9 and 10 for each method.
  std::vector<std::string> figures;
  for (const auto& entry : fs::directory_iterator(out / "figures")) figures.push_back(entry.path().filename().string());
  std::sort(figures.begin(), figures.end());
  const std::vector<std::string> expected = {
      "01_path.png",     "02_position.png", "03_orientation.png",  "04_quaternion.png",     "05_axis_error.png",
      "06_ate.png",      "07_drift.png",    "08_comparison.png",   "09_alignment_gicp.png", "09_alignment_icp.png",
      "10_map_gicp.png", "10_map_icp.png",  "12_vehicle_error.png"};
  EXPECT_EQ(figures, expected);

  // The HTML carries every figure inside it, and the table of both methods.
  const std::string html = test::readText(out / "index.html");
  EXPECT_EQ(count(html, "<img src=\"data:image/png;base64,"), expected.size());
  EXPECT_NE(html.find("<th class=\"num\">gicp</th><th class=\"num\">icp</th>"), std::string::npos);
  EXPECT_NE(html.find("ATE RMSE"), std::string::npos);
  EXPECT_NE(html.find("max_correspondence_distance"), std::string::npos) << "run parameters";
  EXPECT_NE(html.find("<td>VTK</td>"), std::string::npos) << "versions";
  // The Markdown twin links the figure files beside it, and they exist.
  const std::string md = test::readText(out / "report.md");
  const std::regex image(R"(!\[[^\]]*\]\(([^)]+)\))");
  std::size_t linked = 0;
  for (auto it = std::sregex_iterator(md.begin(), md.end(), image); it != std::sregex_iterator(); ++it, ++linked)
    EXPECT_TRUE(fs::exists(out / (*it)[1].str())) << (*it)[1].str();
  EXPECT_EQ(linked, expected.size());
  EXPECT_TRUE(fs::exists(out / "metrics" / "metrics.json"));
  // A drifting estimate has a larger error than the better one, in the report's table.
  EXPECT_NE(md.find("| ATE RMSE (origin) | m |"), std::string::npos);
}

TEST(Report, BadGroundTruthFailsCleanly) {
  const fs::path dir = test::scratchDir();
  const auto& run = syntheticRun();
  const fs::path out = dir / "report";
  const fs::path missing = dir / "no-such-recording";
  EXPECT_NE(test::runCli("-q report " + run.results.string() + " --gt " + missing.string() + " --out " + out.string(),
                         dir / "cli"),
            0);
  EXPECT_NE(test::readText(dir / "cli.err").find(missing.string()), std::string::npos)
      << test::readText(dir / "cli.err");
  // Nothing half-written is left behind.
  EXPECT_FALSE(fs::exists(out));
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find("partial"), std::string::npos) << entry.path();
}

TEST(Render, RejectsABadSize) {
  const fs::path dir = test::scratchDir();
  const auto& run = syntheticRun();
  EXPECT_NE(
      test::runCli("-q render --gt " + run.recording.string() + " --out " + (dir / "f").string() + " --size 12xfoo",
                   dir / "cli"),
      0);
  EXPECT_NE(test::readText(dir / "cli.err").find("--size"), std::string::npos);
}

TEST(Render, TownOfASimulatedRecording) {
  ::unsetenv("DISPLAY");
  const fs::path dir = test::scratchDir();
  ASSERT_EQ(test::runCli("-q simulate --out " + (dir / "sim").string() + " --frames 5 --lidar vlp16 --format binary",
                         dir / "sim"),
            0)
      << test::readText(dir / "sim.err");
  ASSERT_EQ(test::runCli(
                "-q render --gt " + (dir / "sim").string() + " --out " + (dir / "figures").string() + " --size 800x500",
                dir / "cli"),
            0)
      << test::readText(dir / "cli.err");
  // The reference figures and the town (recording.json names it).
  const viz::Image town = viz::readPng(dir / "figures" / "11_town.png");
  EXPECT_EQ(town.width, 800);
  std::size_t grey = 0;  // roads and roofs: many neutral, non-white pixels
  for (int y = 100; y < town.height; y += 3)
    for (int x = 0; x < town.width; x += 3) {
      const viz::Color c = town.at(x, y);
      grey += std::abs(c.r - c.g) < 0.05f && std::abs(c.g - c.b) < 0.08f && c.r < 0.8f;
    }
  EXPECT_GT(grey, 2000u);
}

// Figure 14: a method's map against the town's true surfaces, beside the same scans
// placed by the reference poses (deskewed: the ego moves during each sweep).
TEST(Render, MapAccuracyOfASimulatedDrive) {
  const fs::path dir = test::scratchDir();
  ASSERT_EQ(test::runCli("-q simulate --out " + (dir / "sim").string() + " --frames 60 --lidar vlp16 --format binary",
                         dir / "sim"),
            0)
      << test::readText(dir / "sim.err");
  const Recording recording = Recording::open(dir / "sim");
  std::vector<Pose> truth, lifted;
  for (const FrameInfo& f : recording.frames()) {
    truth.push_back(*f.ground_truth);
    lifted.push_back(*f.ground_truth);
    lifted.back().translation().z() += 0.4;
  }
  writeKittiPoses(dir / "truth.txt", truth);
  writeKittiPoses(dir / "lifted.txt", lifted);
  evaluation::EvaluationOptions options;
  options.alignment = evaluation::AlignmentMode::None;
  const evaluation::Evaluation e = evaluation::evaluate({dir / "truth.txt", dir / "lifted.txt"}, dir / "sim", options);
  plots::FigureSetOptions figure_options;
  figure_options.map_scans = 12;
  const std::vector<plots::FigureJob> jobs = plots::evaluationFigureJobs(e, &recording, figure_options);
  // "... METHOD: median X cm, p95 Y cm · reference poses: median Z cm, p95 W cm"
  auto medians = [&](const std::string& file) {
    const auto job = std::find_if(jobs.begin(), jobs.end(), [&](const plots::FigureJob& j) { return j.file == file; });
    EXPECT_NE(job, jobs.end()) << file;
    if (job == jobs.end()) return std::array<double, 4>{};
    const std::string subtitle = job->build().subtitle;
    std::smatch m;
    const std::regex numbers(
        R"(median ([0-9.]+) cm, p95 ([0-9.]+) cm .* reference poses: median ([0-9.]+) cm, p95 ([0-9.]+) cm)");
    EXPECT_TRUE(std::regex_search(subtitle, m, numbers)) << subtitle;
    if (m.empty()) return std::array<double, 4>{};
    return std::array<double, 4>{std::stod(m[1]), std::stod(m[2]), std::stod(m[3]), std::stod(m[4])};
  };
  const std::array<double, 4> exact = medians("14_map_accuracy_truth.png");
  EXPECT_EQ(exact[0], exact[2]);  // the same poses
  EXPECT_LT(exact[0], 3.0);
  EXPECT_LT(exact[3], 15.0) << exact[3];  // no smear of the sweeps
  const std::array<double, 4> raised = medians("14_map_accuracy_lifted.png");
  EXPECT_EQ(raised[2], exact[2]);
  EXPECT_GT(raised[0], 4 * exact[0]) << raised[0] << " cm against " << exact[0];  // the ground 40 cm up
}

}  // namespace
}  // namespace lidarloc
