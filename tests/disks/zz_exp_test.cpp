#include <gtest/gtest.h>
#include <chrono>
#include "disks_test_util.hpp"
#include "isoparam/charts.hpp"
namespace isoparam { namespace {
void show(const DisksResult& r) {
  for (const auto& s : r.steps) std::cout << "  " << s.action << " | " << s.target << " | " << s.detail << "\n";
  for (const auto& c : r.charts) std::cout << "  chart " << c.name << " v " << c.surface.mesh.num_vertices() << " flipped " << c.quality.flipped << " degenerate " << c.quality.degenerate << " conformal_mean " << c.quality.conformal_mean << " area_mean " << c.quality.conformal_area_mean << " arealog " << c.quality.area_log_rms << " angle_err " << c.quality.angle_error_mean_deg << " stretch " << c.quality.stretch_l2 << "\n";
  std::cout << "  total " << r.timings.total << " close " << r.timings.close_tunnels << " smooth " << r.timings.smooth << " cut " << r.timings.cut << " param " << r.timings.parameterize << "\n";
}
TEST(Exp, Brain) {
  const Volume v = read_nrrd(testing::shared_file("mricron_ch2_brainmask_181x217x181.nrrd"));
  const char* mode = std::getenv("EXP");
  std::string m = mode ? mode : "plain";
  DisksOptions o;
  if (m.find("cut") != std::string::npos) o.cuts = {parse_plane_cut("x=90")};
  if (m.find("smooth") != std::string::npos) o.smooth = true;
  if (m.find("umb") != std::string::npos) o.shroud.energy = ShroudEnergy::Umbrella;
  if (const char* c = std::getenv("CLAMP")) o.shroud.edge_clamp = std::atof(c);
  if (m.find("close") != std::string::npos) o.close_tunnels = true;
  const DisksResult r = flatten_disks(v, 0.5, o);
  show(r);
  if (m.find("write") != std::string::npos) {
    write_charts_mesh(r.packed, "/tmp/brain_charts.obj");
    write_charts_picture(r.packed, "/tmp/brain_charts.png");
    FILE* f = std::fopen("/tmp/brain_report.json", "w"); std::fputs(r.report_json().c_str(), f); std::fclose(f);
  }
}
}}
