// Pictures and the run report: heat-map renders of a synthetic room, the E-curve plot, and
// `ctx3d report` loaded in headless Chromium (no script errors; the screenshot shows the plot).
#include <catch2/catch.hpp>

#include <cairo.h>

#include <cstdlib>

#include "ctx3d/artifacts.hpp"
#include "helpers.hpp"

using namespace ctx3d;

namespace {

// Pixels of a PNG close to an RGB colour.
std::size_t count_colour(const std::string& png, int r, int g, int b, int tol, int* w = nullptr, int* h = nullptr) {
  cairo_surface_t* s = cairo_image_surface_create_from_png(png.c_str());
  if (cairo_surface_status(s) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(s);
    return static_cast<std::size_t>(-1);
  }
  int W = cairo_image_surface_get_width(s), H = cairo_image_surface_get_height(s), stride = cairo_image_surface_get_stride(s);
  if (w) *w = W;
  if (h) *h = H;
  const unsigned char* d = cairo_image_surface_get_data(s);
  std::size_t n = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      uint32_t px = *reinterpret_cast<const uint32_t*>(d + y * stride + x * 4);
      int pr = (px >> 16) & 0xff, pg = (px >> 8) & 0xff, pb = px & 0xff;
      n += std::abs(pr - r) <= tol && std::abs(pg - g) <= tol && std::abs(pb - b) <= tol;
    }
  cairo_surface_destroy(s);
  return n;
}

// A kitchen, its trash-bin candidates, probabilities that know the answer, pictures,
// an evaluation and its plot.
const char* kGraph = R"(<graph seed="1">
  <node id="synth" stage="scene.synthesize"><param name="rooms" value="1"/><param name="places" value="kitchen"/>
    <param name="write" value="false"/></node>
  <node id="world" stage="scene.transform"><input port="scene" from="synth.scenes"/></node>
  <node id="cand" stage="scene.candidates"><param name="object_size" value="0.3"/><param name="object_class" value="trash bin"/>
    <input port="scene" from="world.scene"/></node>
  <node id="probs" stage="test.label_probabilities"><param name="object_class" value="trash bin"/>
    <input port="candidates" from="cand.candidates"/></node>
  <node id="pictures" stage="render.heatmap"><param name="width" value="600"/><param name="height" value="450"/>
    <input port="scene" from="world.scene"/><input port="candidates" from="cand.candidates"/>
    <input port="probabilities" from="probs.probabilities"/></node>
  <node id="room_pictures" stage="render.heatmap"><param name="width" value="600"/><param name="height" value="450"/>
    <param name="scale" value="room"/><param name="top_fraction" value="1"/><param name="views" value="top"/>
    <param name="file" value="pictures/room_scale_{scene}_{view}.png"/>
    <input port="scene" from="world.scene"/><input port="candidates" from="cand.candidates"/>
    <input port="probabilities" from="probs.probabilities"/></node>
  <node id="evaluate" stage="evaluate.context"><param name="bootstrap" value="0"/>
    <input port="probabilities" from="probs.probabilities"/><input port="candidates" from="cand.candidates"/>
    <input port="scenes" from="world.scene"/></node>
  <node id="plot" stage="plot.curves"><input port="table" from="evaluate.curves"/></node>
</graph>)";
}  // namespace

TEST_CASE("pictures: heat-map renders, the E-curve plot and the HTML report in headless Chromium", "[pictures]") {
  TempDir t;
  auto r = run_graph_with(full_registry(), t, kGraph, "pictures.xml");
  INFO(r.res.error << r.log);
  REQUIRE(r.res.ok);
  std::string out = r.res.out_dir;
  // Top-down and perspective renders: sized as asked, with high-probability (turbo red)
  // candidates and the magenta outline of the annotated bins.
  for (std::string view : {"top", "perspective"}) {
    std::string png = out + "/pictures/room_000_kitchen_" + view + ".png";
    INFO(png);
    REQUIRE(fs::exists(png));
    int w = 0, h = 0;
    std::size_t red = count_colour(png, 0x7a, 0x04, 0x03, 60, &w, &h);
    CHECK(w == 600);
    CHECK(h == 450);
    CHECK(red > 20);
    CHECK(count_colour(png, 230, 25, 153, 30) > 20);  // the dashed outline
  }
  // scale=room: the drawn range's top (the bins' 0.9) is the colour bar's top, turbo(1),
  // which on the fixed 0..1 scale only the bar itself shows.
  {
    std::string room_png = out + "/pictures/room_scale_room_000_kitchen_top.png";
    REQUIRE(fs::exists(room_png));
    std::size_t top_room = count_colour(room_png, 204, 31, 13, 8);
    std::size_t top_fixed = count_colour(out + "/pictures/room_000_kitchen_top.png", 204, 31, 13, 8);
    CHECK(top_room > top_fixed + 100);
  }
  // The kitchen bin is found: every positive got 0.9.
  auto m = r.get<Metrics>("evaluate", "metrics");
  REQUIRE(m);
  CHECK(m->at("model.object_hit_rate") == Approx(1.0));
  // The plot: SVG and PNG, the model's curve in red.
  REQUIRE(fs::exists(out + "/plots/e_curve.svg"));
  CHECK(read_text_file(out + "/plots/e_curve.svg").find("<svg") != std::string::npos);
  CHECK(count_colour(out + "/plots/e_curve.png", 217, 51, 38, 25) > 200);

  // The report: one self-contained page.
  std::string cli = std::string(CTX3D_BINARY_DIR) + "/ctx3d";
  REQUIRE(std::system((cli + " report " + out + " > " + t / "report.log" + " 2>&1").c_str()) == 0);
  std::string html = read_text_file(out + "/report.html");
  CHECK(html.find("data:image/png;base64,") != std::string::npos);
  CHECK(html.find("data:image/svg+xml;base64,") != std::string::npos);
  CHECK(html.find("model.E(5%)") != std::string::npos);
  // The evidence comes first: the model-vs-competitors table before any other metric table.
  auto vs = html.find("Model vs competitors");
  CHECK(vs != std::string::npos);
  CHECK(vs < html.find("model.E(5%)"));
  CHECK(html.find("random (expected value)") != std::string::npos);
  CHECK(html.find("src=\"http") == std::string::npos);  // nothing fetched from elsewhere

  // Headless Chromium: the page's script ran (it marks the body) with no errors, and the
  // screenshot shows the plot's red model curve.
  REQUIRE(std::system("command -v chromium > /dev/null") == 0);
  std::string flags = " --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1300,2600 "
                      "--enable-logging=stderr --v=0 ";
  std::string url = "file://" + out + "/report.html";
  int rc = std::system(("chromium" + flags + "--dump-dom " + url + " > " + t / "dom.html" + " 2> " + t / "dom.log").c_str());
  REQUIRE(rc == 0);
  std::string dom = read_text_file(t / "dom.html"), log = read_text_file(t / "dom.log");
  CHECK(dom.find("data-report-ready=\"1\"") != std::string::npos);
  INFO(log);
  CHECK(log.find("Uncaught") == std::string::npos);
  CHECK(log.find(":CONSOLE(") == std::string::npos);
  rc = std::system(("chromium" + flags + "--screenshot=" + t / "shot.png " + url + " > /dev/null 2>&1").c_str());
  REQUIRE(rc == 0);
  REQUIRE(fs::exists(t / "shot.png"));
  CHECK(count_colour(t / "shot.png", 217, 51, 38, 30) > 200);
  fs::copy_file(t / "shot.png", fs::path(CTX3D_BINARY_DIR) / "report_screenshot.png", fs::copy_options::overwrite_existing);
}

TEST_CASE("pcl_viewer opens a synthesized room under Xvfb and its screenshot shows it", "[pictures][viewer]") {
  REQUIRE(std::system("command -v pcl_viewer && command -v xvfb-run && command -v xdotool > /dev/null") == 0);
  TempDir t;
  auto r = run_graph_with(full_registry(), t, R"(<graph seed="1"><node id="synth" stage="scene.synthesize">
    <param name="rooms" value="1"/><param name="places" value="kitchen"/></node></graph>)", "viewer.xml");
  REQUIRE(r.res.ok);
  std::string pcd = r.res.out_dir + "/scenes/room_000_kitchen.pcd", png = t / "viewer.png";
  std::string cmd = "xvfb-run -a -s '-screen 0 1280x1024x24' " + std::string(CTX3D_SOURCE_DIR) + "/scripts/viewer_screenshot.sh " +
                    pcd + " " + png + " > " + t / "viewer.log" + " 2>&1";
  int rc = std::system(cmd.c_str());
  INFO(read_text_file(t / "viewer.log"));
  REQUIRE(rc == 0);
  int w = 0, h = 0;
  std::size_t white = count_colour(png, 255, 255, 255, 3, &w, &h);
  REQUIRE(w > 100);
  // The background is white; the room's walls, floor and furniture cover a good part of it.
  CHECK(white < static_cast<std::size_t>(w) * h * 9 / 10);
  fs::copy_file(png, fs::path(CTX3D_BINARY_DIR) / "viewer_screenshot.png", fs::copy_options::overwrite_existing);
}

// Pixels that differ by more than tol in any channel between two PNGs of the same size.
std::size_t changed_pixels(const std::string& a, const std::string& b, int tol) {
  cairo_surface_t* s[2] = {cairo_image_surface_create_from_png(a.c_str()), cairo_image_surface_create_from_png(b.c_str())};
  std::size_t n = 0;
  if (cairo_surface_status(s[0]) == CAIRO_STATUS_SUCCESS && cairo_surface_status(s[1]) == CAIRO_STATUS_SUCCESS &&
      cairo_image_surface_get_width(s[0]) == cairo_image_surface_get_width(s[1]) &&
      cairo_image_surface_get_height(s[0]) == cairo_image_surface_get_height(s[1])) {
    int W = cairo_image_surface_get_width(s[0]), H = cairo_image_surface_get_height(s[0]);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        bool diff = false;
        for (int c = 0; c < 3; ++c) {
          auto px = [&](int k) {
            const unsigned char* d = cairo_image_surface_get_data(s[k]) + y * cairo_image_surface_get_stride(s[k]);
            return (*reinterpret_cast<const uint32_t*>(d + x * 4) >> (8 * c)) & 0xff;
          };
          diff |= std::abs(static_cast<int>(px(0)) - static_cast<int>(px(1))) > tol;
        }
        n += diff;
      }
  }
  cairo_surface_destroy(s[0]);
  cairo_surface_destroy(s[1]);
  return n;
}

TEST_CASE("ctx3d annotate: shift+click picks on a real scan under Xvfb write the centres scene.annotate reads",
          "[pictures][viewer]") {
  REQUIRE(std::system("command -v xvfb-run && command -v xdotool > /dev/null") == 0);
  TempDir t;
  const std::string scene = shared_data("mosd/test3.pcd"), centres = t / "test3.centres.txt";
  const std::string ctx3d_exe = std::string(CTX3D_BINARY_DIR) + "/ctx3d";
  auto session = [&](const std::string& mode) {
    std::string cmd = "xvfb-run -a -s '-screen 0 1280x1024x24' " + std::string(CTX3D_SOURCE_DIR) +
                      "/tests/annotate_session.sh " + ctx3d_exe + " " + scene + " " + centres + " " + t / "shots" + " " +
                      mode + " > " + t / (mode + ".log") + " 2>&1";
    int rc = std::system(cmd.c_str());
    INFO(read_text_file(t / (mode + ".log")));
    REQUIRE(rc == 0);
    return read_text_file(t / (mode + ".log"));
  };
  auto log = session("session");
  // Two mug picks, 'n', two bowl picks, 'd' undoes the last: three centres.
  REQUIRE(fs::exists(centres));
  std::ifstream in(centres);
  std::vector<std::array<double, 3>> xyz;
  std::vector<std::string> cls;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::array<double, 3> p;
    std::string c;
    double r;
    REQUIRE(static_cast<bool>(ss >> p[0] >> p[1] >> p[2] >> c >> r));
    CHECK(r == Approx(0.05));
    xyz.push_back(p);
    cls.push_back(c);
  }
  INFO(log);
  REQUIRE(cls == std::vector<std::string>{"mug", "mug", "bowl"});
  CHECK(log.find("centre 4:") != std::string::npos);  // the fourth pick happened and was undone
  // Every pick is a point of the scan (the viewer picks points, in the file's frame).
  auto g = run_graph(t, R"(<graph>
    <node id="read" stage="scene.read"><param name="path" value=")" + scene + R"("/></node>
    <node id="ann" stage="scene.annotate"><param name="centres" value=")" + centres + R"("/>
      <input port="scene" from="read.scenes"/></node></graph>)");
  INFO(g.res.error << g.log);
  REQUIRE(g.res.ok);
  auto in_scene = g.get<Scene>("read", "scenes");
  auto out = g.get<Scene>("ann", "scene");
  REQUIRE(out);
  for (auto& p : xyz) {
    double best = 1e9;
    for (auto& q : *in_scene->cloud)
      best = std::min(best, std::hypot(q.x - p[0], q.y - p[1], q.z - p[2]));
    CHECK(best < 1e-4);
  }
  // scene.annotate labels the points within 5 cm of them as mug and bowl.
  REQUIRE(!out->labels_of("mug").empty());
  REQUIRE(!out->labels_of("bowl").empty());
  std::size_t mug = 0, bowl = 0;
  for (auto& q : *out->cloud) {
    mug += q.label == out->labels_of("mug")[0];
    bowl += q.label == out->labels_of("bowl")[0];
  }
  CHECK(mug > 100);
  CHECK(bowl > 100);
  // The screenshot after the picks shows the spheres: a good part of the view changed.
  std::size_t changed = changed_pixels(t / "shots/before.png", t / "shots/after.png", 40);
  CHECK(changed > 5000);
  fs::copy_file(t / "shots/after.png", fs::path(CTX3D_BINARY_DIR) / "annotate_screenshot.png",
                fs::copy_options::overwrite_existing);
  // Opening the file again loads the centres and leaves them as they were.
  auto before = read_text_file(centres);
  auto again = session("reopen");
  CHECK(again.find("loaded 3 centres") != std::string::npos);
  CHECK(read_text_file(centres) == before);
}
