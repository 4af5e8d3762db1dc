// Tests of cloud_io (loading, layouts, labels, atomic writing) and of the tabletop_segment and
// tabletop_eval executables, run as processes on scenes generated here.
#include <gtest/gtest.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>
#include <sys/wait.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tools/cloud_file_check.h"
#include "tools/cloud_io.h"
#include "tools/eval.h"

#ifndef TABLETOP_SEGMENT_EXE
#error "TABLETOP_SEGMENT_EXE must be defined to the tabletop_segment executable"
#endif
#ifndef TABLETOP_EVAL_EXE
#error "TABLETOP_EVAL_EXE must be defined to the tabletop_eval executable"
#endif

namespace
{

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// A synthetic organized RGB-D scene: a pinhole camera 0.6 m above a table, pitched down 35 deg,
// looking at two boxes standing on it. Ground truth in the label field: 0 no return, 1 table,
// 20 and 21 the boxes (mOSD's convention).

struct Box
{
  Eigen::Vector3f min, max;  // world frame: x right, y down, z forward
  uint8_t r, g, b;
  uint32_t label;
};

constexpr float kCameraHeight = 0.6f;  // table plane at world y = kCameraHeight

/// Ray / axis-aligned box intersection (slabs); returns the entry distance or +inf.
float hitBox(const Eigen::Vector3f& d, const Box& b)
{
  float t0 = 0.f, t1 = std::numeric_limits<float>::infinity();
  for (int k = 0; k < 3; ++k)
  {
    if (std::abs(d[k]) < 1e-9f)
    {
      if (0.f < b.min[k] || 0.f > b.max[k]) return std::numeric_limits<float>::infinity();
      continue;
    }
    float a = b.min[k] / d[k], c = b.max[k] / d[k];
    if (a > c) std::swap(a, c);
    t0 = std::max(t0, a);
    t1 = std::min(t1, c);
  }
  return t0 <= t1 && t0 > 0.f ? t0 : std::numeric_limits<float>::infinity();
}

pcl::PointCloud<pcl::PointXYZRGBL> makeScene(uint32_t width = 320, uint32_t height = 240)
{
  const std::vector<Box> boxes = {
      {{-0.20f, kCameraHeight - 0.15f, 0.78f}, {-0.08f, kCameraHeight, 0.90f}, 200, 30, 30, 20},
      {{0.06f, kCameraHeight - 0.20f, 0.85f}, {0.16f, kCameraHeight, 0.95f}, 30, 40, 210, 21},
  };
  const float f = 262.5f * static_cast<float>(width) / 320.f;
  const float cx = 0.5f * static_cast<float>(width), cy = 0.5f * static_cast<float>(height);
  const float pitch = 35.f * static_cast<float>(M_PI) / 180.f;
  Eigen::Matrix3f R;  // camera -> world: optical axis (0,0,1) -> (0, sin, cos)
  R << 1, 0, 0, 0, std::cos(pitch), std::sin(pitch), 0, -std::sin(pitch), std::cos(pitch);

  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  cloud.resize(static_cast<std::size_t>(width) * height);
  cloud.width = width;
  cloud.height = height;
  cloud.is_dense = false;
  uint32_t rng = 12345u;
  auto noise = [&rng]() {  // deterministic, +-1 mm
    rng = rng * 1664525u + 1013904223u;
    return (static_cast<float>(rng >> 8) / 16777216.f - 0.5f) * 0.002f;
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (uint32_t v = 0; v < height; ++v)
    for (uint32_t u = 0; u < width; ++u)
    {
      const Eigen::Vector3f dc((static_cast<float>(u) - cx) / f, (static_cast<float>(v) - cy) / f, 1.f);
      const Eigen::Vector3f dw = R * dc;
      float best = std::numeric_limits<float>::infinity();
      uint8_t r = 0, g = 0, b = 0;
      uint32_t label = 0;
      if (dw.y() > 1e-6f)
      {
        const float t = kCameraHeight / dw.y();
        const Eigen::Vector3f p = t * dw;
        if (p.x() > -0.5f && p.x() < 0.5f && p.z() > 0.45f && p.z() < 1.35f)
        {
          best = t;
          r = 150, g = 110, b = 70;
          label = 1;
        }
      }
      for (const Box& bx : boxes)
      {
        const float t = hitBox(dw, bx);
        if (t < best)
        {
          best = t;
          r = bx.r, g = bx.g, b = bx.b;
          label = bx.label;
        }
      }
      pcl::PointXYZRGBL& q = cloud.at(u, v);
      if (std::isfinite(best))
      {
        const Eigen::Vector3f pc = R.transpose() * (best * dw);  // back into the camera frame
        q.x = pc.x();
        q.y = pc.y();
        q.z = pc.z() + noise();
        q.r = r, q.g = g, q.b = b, q.a = 255;
        q.label = label;
      }
      else
      {
        q.x = q.y = q.z = nan;
        q.rgba = 0;
        q.label = 0;
      }
    }
  return cloud;
}

pcl::PointCloud<pcl::PointXYZRGB> withoutLabels(const pcl::PointCloud<pcl::PointXYZRGBL>& in)
{
  pcl::PointCloud<pcl::PointXYZRGB> out;
  pcl::copyPointCloud(in, out);
  return out;
}

std::string readFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeFile(const std::string& path, const std::string& text)
{
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::vector<std::string> listDir(const std::string& dir)
{
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::size_t countLines(const std::string& s)
{
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

struct RunResult
{
  int code = -1;
  std::string out, err;
};

class Tools : public ::testing::Test
{
protected:
  void SetUp() override
  {
    std::string tmpl = (fs::temp_directory_path() / "tabletop_cli_XXXXXX").string();
    ASSERT_NE(::mkdtemp(&tmpl[0]), nullptr);
    root_ = tmpl;
    in_ = root_ + "/in";
    out_ = root_ + "/out";
    fs::create_directories(in_);
    fs::create_directories(out_);
  }
  void TearDown() override
  {
    std::error_code ec;
    fs::remove_all(root_, ec);
  }

  /// Runs exe with args (already quoted as needed); captures stdout, stderr and the exit code.
  RunResult run(const std::string& exe, const std::string& args) const
  {
    const std::string err_file = root_ + "/stderr.txt";
    const std::string cmd = "'" + exe + "' " + args + " 2>'" + err_file + "'";
    RunResult r;
    FILE* p = ::popen(cmd.c_str(), "r");
    if (!p) return r;
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
    const int status = ::pclose(p);
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.err = readFile(err_file);
    return r;
  }
  RunResult segment(const std::string& args) const { return run(TABLETOP_SEGMENT_EXE, args); }
  RunResult eval(const std::string& args) const { return run(TABLETOP_EVAL_EXE, args); }

  static std::string q(const std::string& s) { return "'" + s + "'"; }

  std::string root_, in_, out_;
};

/// Checks a label output against the scene's ground truth: same layout, both boxes labelled with
/// distinct non-zero labels, the table (nearly) unlabelled.
void expectLabelsMatchScene(const std::string& labels_path, const pcl::PointCloud<pcl::PointXYZRGBL>& scene)
{
  pcl::PCLPointCloud2 blob;
  const bool ply = labels_path.size() > 4 && labels_path.compare(labels_path.size() - 4, 4, ".ply") == 0;
  ASSERT_EQ(ply ? pcl::io::loadPLYFile(labels_path, blob) : pcl::io::loadPCDFile(labels_path, blob), 0) << labels_path;
  std::vector<std::string> names;
  for (const auto& f : blob.fields) names.push_back(f.name);
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "label"}));
  pcl::PointCloud<pcl::PointXYZL> labels;
  pcl::fromPCLPointCloud2(blob, labels);
  ASSERT_EQ(labels.width, scene.width);
  ASSERT_EQ(labels.height, scene.height);
  ASSERT_EQ(labels.size(), scene.size());

  std::map<uint32_t, std::map<uint32_t, std::size_t>> hist;  // gt -> pred -> count
  for (std::size_t i = 0; i < scene.size(); ++i)
  {
    // same point order: coordinates are the input's
    if (std::isfinite(scene[i].x))
      ASSERT_FLOAT_EQ(labels[i].z, scene[i].z) << "point " << i;
    else
      ASSERT_FALSE(std::isfinite(labels[i].x)) << "point " << i;
    ++hist[scene[i].label][labels[i].label];
  }
  auto majority = [&](uint32_t gt, double* fraction)
  {
    std::size_t total = 0, best = 0;
    uint32_t best_label = 0;
    for (const auto& kv : hist[gt])
    {
      total += kv.second;
      if (kv.second > best) best = kv.second, best_label = kv.first;
    }
    *fraction = total ? static_cast<double>(best) / static_cast<double>(total) : 0.0;
    return best_label;
  };
  double fa = 0, fb = 0, ft = 0;
  const uint32_t la = majority(20, &fa), lb = majority(21, &fb), lt = majority(1, &ft);
  EXPECT_NE(la, 0u) << "box A not labelled";
  EXPECT_NE(lb, 0u) << "box B not labelled";
  EXPECT_NE(la, lb) << "the two boxes got the same label";
  EXPECT_GT(fa, 0.9);
  EXPECT_GT(fb, 0.9);
  EXPECT_EQ(lt, 0u);
  EXPECT_GT(ft, 0.98) << "table points labelled as object";
  for (const auto& kv : hist[0])
    EXPECT_EQ(kv.first, 0u) << kv.second << " points without a return got label " << kv.first;
}

// ------------------------------------------- cloud_io -------------------------------------------

TEST_F(Tools, GeneratedSceneIsSane)
{
  const auto scene = makeScene();
  std::map<uint32_t, std::size_t> n;
  for (const auto& p : scene) ++n[p.label];
  EXPECT_GT(n[1], 20000u);
  EXPECT_GT(n[20], 1000u);
  EXPECT_GT(n[21], 1000u);
  EXPECT_GT(n[0], 100u);  // rays that miss the table
}

TEST_F(Tools, LoadsPcdWithRgbLabelsOrganized)
{
  const auto scene = makeScene();
  const std::string path = in_ + "/scene.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(path, scene), 0);
  const tabletop::LoadedCloud c = tabletop::loadCloud(path);
  EXPECT_EQ(c.layout, tabletop::PointLayout::XYZRGB);
  EXPECT_EQ(c.width, scene.width);
  EXPECT_EQ(c.height, scene.height);
  ASSERT_TRUE(c.xyzrgb);
  EXPECT_FALSE(c.xyz);
  EXPECT_EQ(c.xyzrgb->width, scene.width);
  EXPECT_EQ(c.xyzrgb->height, scene.height);
  ASSERT_TRUE(c.has_labels);
  ASSERT_EQ(c.labels.size(), scene.size());
  for (std::size_t i = 0; i < scene.size(); i += 97)
  {
    EXPECT_EQ(c.labels[i], scene[i].label);
    if (std::isfinite(scene[i].x))
    {
      EXPECT_EQ((*c.xyzrgb)[i].r, scene[i].r);
      EXPECT_EQ((*c.xyzrgb)[i].b, scene[i].b);
    }
  }
  // withTypedCloud hands over the XYZRGB cloud
  const std::size_t n = tabletop::withTypedCloud(
      c,
      [](const auto& cloud)
      {
        return std::is_same<typename std::decay_t<decltype(cloud)>::PointType, pcl::PointXYZRGB>::value ? cloud.size()
                                                                                                        : 0;
      });
  EXPECT_EQ(n, scene.size());
}

TEST_F(Tools, RgbaUint32FieldBecomesXYZRGBColor)
{
  // mOSD stores color as "rgba" uint32: build such a blob from the scene (PointXYZRGB has "rgb" float).
  const auto scene = makeScene(64, 48);
  pcl::PCLPointCloud2 blob;
  pcl::toPCLPointCloud2(withoutLabels(scene), blob);
  bool renamed = false;
  for (auto& f : blob.fields)
    if (f.name == "rgb")
    {
      f.name = "rgba";
      f.datatype = pcl::PCLPointField::UINT32;
      renamed = true;
    }
  ASSERT_TRUE(renamed);
  const std::string path = in_ + "/rgba.pcd";
  ASSERT_EQ(pcl::io::savePCDFile(path, blob, Eigen::Vector4f::Zero(), Eigen::Quaternionf::Identity(), true), 0);
  const auto names = tabletop::pcdFieldNames(path);
  ASSERT_NE(std::find(names.begin(), names.end(), "rgba"), names.end());
  ASSERT_EQ(std::find(names.begin(), names.end(), "rgb"), names.end());
  const tabletop::LoadedCloud c = tabletop::loadCloud(path);
  ASSERT_EQ(c.layout, tabletop::PointLayout::XYZRGB);
  ASSERT_TRUE(c.xyzrgb);
  std::size_t colored = 0;
  for (std::size_t i = 0; i < scene.size(); ++i)
  {
    if (!std::isfinite(scene[i].x)) continue;
    ASSERT_EQ((*c.xyzrgb)[i].r, scene[i].r) << i;
    ASSERT_EQ((*c.xyzrgb)[i].g, scene[i].g) << i;
    ASSERT_EQ((*c.xyzrgb)[i].b, scene[i].b) << i;
    colored += scene[i].r > 0;
  }
  EXPECT_GT(colored, 1000u);
}

TEST_F(Tools, MosdRgbaMatchesTheFile)
{
  const char* env = std::getenv("TABLETOP_MOSD_DIR");
  const std::string dir = env && *env ? env : std::string(TABLETOP_SOURCE_DIR "/../shared/data/mosd/learn");
  const std::string path = dir + "/learn0.pcd";
  if (!fs::exists(path)) GTEST_SKIP() << path << " not found (set TABLETOP_MOSD_DIR)";
  const tabletop::LoadedCloud c = tabletop::loadCloud(path);
  ASSERT_EQ(c.layout, tabletop::PointLayout::XYZRGB);
  ASSERT_TRUE(c.has_labels);
  EXPECT_EQ(c.width, 640u);
  EXPECT_EQ(c.height, 480u);
  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile(path, blob), 0);
  const pcl::PCLPointField* rgba = nullptr;
  const pcl::PCLPointField* label = nullptr;
  for (const auto& f : blob.fields)
  {
    if (f.name == "rgba") rgba = &f;
    if (f.name == "label") label = &f;
  }
  ASSERT_NE(rgba, nullptr);
  ASSERT_NE(label, nullptr);
  ASSERT_EQ(rgba->datatype, pcl::PCLPointField::UINT32);
  std::size_t checked = 0, nonblack = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
  {
    uint32_t raw, lab;
    std::memcpy(&raw, &blob.data[i * blob.point_step + rgba->offset], 4);
    std::memcpy(&lab, &blob.data[i * blob.point_step + label->offset], 4);
    ASSERT_EQ(c.labels[i], lab);
    const auto& p = (*c.xyzrgb)[i];
    if (!std::isfinite(p.x)) continue;
    ASSERT_EQ(p.r, (raw >> 16) & 0xff) << i;
    ASSERT_EQ(p.g, (raw >> 8) & 0xff) << i;
    ASSERT_EQ(p.b, raw & 0xff) << i;
    ++checked;
    nonblack += (raw & 0xffffff) != 0;
  }
  EXPECT_GT(checked, 100000u);
  EXPECT_GT(nonblack, checked / 2);
}

TEST_F(Tools, LoadsXyzAndIntensityLayoutsAndOtherTypes)
{
  pcl::PointCloud<pcl::PointXYZI> ci;
  for (int i = 0; i < 10; ++i)
  {
    pcl::PointXYZI p;
    p.x = 0.1f * i, p.y = 0.f, p.z = 1.f, p.intensity = static_cast<float>(i);
    ci.push_back(p);
  }
  const std::string pi = in_ + "/i.pcd";
  ASSERT_EQ(pcl::io::savePCDFileASCII(pi, ci), 0);
  const tabletop::LoadedCloud li = tabletop::loadCloud(pi);
  EXPECT_EQ(li.layout, tabletop::PointLayout::XYZI);
  ASSERT_TRUE(li.xyzi);
  EXPECT_FLOAT_EQ((*li.xyzi)[7].intensity, 7.f);
  EXPECT_FALSE(li.has_labels);

  // double coordinates, uint8 intensity, uint16 labels (hand-written PCD)
  const std::string pd = in_ + "/d.pcd";
  writeFile(pd,
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity label\nSIZE 8 8 8 1 2\nTYPE F F F U U\n"
            "COUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n"
            "0.5 -0.25 1.5 200 7\n1 2 3 4 65535\n");
  const tabletop::LoadedCloud ld = tabletop::loadCloud(pd);
  EXPECT_EQ(ld.layout, tabletop::PointLayout::XYZI);
  ASSERT_TRUE(ld.xyzi);
  EXPECT_FLOAT_EQ((*ld.xyzi)[0].x, 0.5f);
  EXPECT_FLOAT_EQ((*ld.xyzi)[0].y, -0.25f);
  EXPECT_FLOAT_EQ((*ld.xyzi)[0].z, 1.5f);
  EXPECT_FLOAT_EQ((*ld.xyzi)[0].intensity, 200.f);
  ASSERT_TRUE(ld.has_labels);
  EXPECT_EQ(ld.labels, (std::vector<uint32_t>{7, 65535}));

  const std::string px = in_ + "/x.pcd";
  writeFile(px,
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3\n");
  const tabletop::LoadedCloud lx = tabletop::loadCloud(px);
  EXPECT_EQ(lx.layout, tabletop::PointLayout::XYZ);
  ASSERT_TRUE(lx.xyz);
  EXPECT_FLOAT_EQ((*lx.xyz)[0].z, 3.f);
}

TEST_F(Tools, LoadErrorsAreOneLineReasons)
{
  auto reason = [](const std::string& path) -> std::string
  {
    try
    {
      tabletop::loadCloud(path);
    }
    catch (const tabletop::CloudIoError& e)
    {
      return e.what();
    }
    return "(loaded)";
  };
  writeFile(in_ + "/empty.pcd", "");
  writeFile(in_ + "/garbage.pcd", "this is not a point cloud\n\x01\x02\x03 at all\n");
  writeFile(in_ + "/garbage.ply", "this is not a ply\n");
  writeFile(in_ + "/noxyz.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2\n3 4\n");
  writeFile(in_ + "/truncated.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1000\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1000\nDATA binary\nabcdefgh");
  writeFile(in_ + "/truncated.ply",
            "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
            "end_header\n1 2 3\n");
  writeFile(in_ + "/notes.txt", "hello\n");
  writeFile(in_ + "/badlabel.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 1\n"
            "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 1\nDATA ascii\n1 2 3 -1.5\n");

  const std::map<std::string, std::string> expected = {
      {"missing.pcd", "No such file or directory"},
      {"empty.pcd", "empty file"},
      {"garbage.pcd", "not a PCD file"},
      {"garbage.ply", "not a PLY file"},
      {"noxyz.pcd", "no x/y/z fields"},
      {"truncated.pcd", "truncated PCD data"},
      {"truncated.ply", "truncated PLY data"},
      {"notes.txt", "not a point cloud file"},
      {"badlabel.pcd", "field 'label'"},
      {"", "is a directory"},
  };
  for (const auto& kv : expected)
  {
    const std::string r = reason(in_ + "/" + kv.first);
    EXPECT_NE(r.find(kv.second), std::string::npos) << kv.first << ": " << r;
    EXPECT_EQ(r.find('\n'), std::string::npos) << kv.first << ": " << r;
  }
}

TEST_F(Tools, LabelCloudKeepsLayoutAndIsWrittenAtomically)
{
  const auto scene = withoutLabels(makeScene(40, 30));
  std::vector<uint32_t> labels(scene.size());
  for (std::size_t i = 0; i < labels.size(); ++i) labels[i] = static_cast<uint32_t>(i % 5);
  const auto lc = tabletop::makeLabelCloud(scene, labels);
  EXPECT_EQ(lc.width, 40u);
  EXPECT_EQ(lc.height, 30u);
  const std::string path = out_ + "/labels.pcd";
  writeFile(path, "old content");
  tabletop::writePcdAtomic(path, lc);
  EXPECT_EQ(listDir(out_), (std::vector<std::string>{"labels.pcd"}));  // no temporary left
  pcl::PointCloud<pcl::PointXYZL> back;
  ASSERT_EQ(pcl::io::loadPCDFile(path, back), 0);
  EXPECT_EQ(back.width, 40u);
  EXPECT_EQ(back.height, 30u);
  for (std::size_t i = 0; i < back.size(); ++i) ASSERT_EQ(back[i].label, labels[i]);

  // wrong label count: error, the file stays as it was
  const std::string before = readFile(path);
  EXPECT_THROW(tabletop::makeLabelCloud(scene, std::vector<uint32_t>(3)), tabletop::CloudIoError);
  // unwritable place: error, nothing left behind
  EXPECT_THROW(tabletop::writePcdAtomic(out_ + "/no/such/dir/x.pcd", lc), tabletop::CloudIoError);
  EXPECT_EQ(readFile(path), before);
  EXPECT_EQ(listDir(out_), (std::vector<std::string>{"labels.pcd"}));

  // an empty cloud can be written too
  tabletop::writePcdAtomic(out_ + "/empty.pcd", pcl::PointCloud<pcl::PointXYZL>());
  EXPECT_TRUE(fs::exists(out_ + "/empty.pcd"));
}

TEST(Eval, CategoriesNaturalOrderAndPercentiles)
{
  EXPECT_EQ(tabletop::mosdCategory("learn0.pcd"), "boxes");
  EXPECT_EQ(tabletop::mosdCategory("learn16.pcd"), "boxes");
  EXPECT_EQ(tabletop::mosdCategory("learn17.pcd"), "stacked boxes");
  EXPECT_EQ(tabletop::mosdCategory("learn24.pcd"), "stacked boxes");
  EXPECT_EQ(tabletop::mosdCategory("learn25.pcd"), "occluded");
  EXPECT_EQ(tabletop::mosdCategory("learn32.pcd"), "occluded");
  EXPECT_EQ(tabletop::mosdCategory("learn33.pcd"), "cylinders");
  EXPECT_EQ(tabletop::mosdCategory("learn44.pcd"), "cylinders");
  EXPECT_EQ(tabletop::mosdCategory("learn45.pcd"), "other");
  EXPECT_EQ(tabletop::mosdCategory("test3.pcd"), "other");
  EXPECT_EQ(tabletop::mosdCategory("learn.pcd"), "other");
  EXPECT_EQ(tabletop::mosdCategory("learnx3.pcd"), "other");
  EXPECT_EQ(tabletop::mosdCategory("clutter7.pcd"), "clutter");  // tabletop_make_scene --clutter

  std::vector<std::string> names = {"learn10.pcd", "learn2.pcd", "learn1.pcd", "a.pcd", "learn02.pcd"};
  std::sort(names.begin(), names.end(), tabletop::naturalLess);
  EXPECT_EQ(names, (std::vector<std::string>{"a.pcd", "learn1.pcd", "learn2.pcd", "learn02.pcd", "learn10.pcd"}));

  const auto t = tabletop::summarizeTimes("x", {5, 1, 4, 2, 3, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20});
  EXPECT_DOUBLE_EQ(t.median_ms, 10.5);
  EXPECT_DOUBLE_EQ(t.p95_ms, 19.0);  // nearest rank: ceil(0.95 * 20) = 19th value
  const auto one = tabletop::summarizeTimes("y", {3.0});
  EXPECT_DOUBLE_EQ(one.median_ms, 3.0);
  EXPECT_DOUBLE_EQ(one.p95_ms, 3.0);
  EXPECT_DOUBLE_EQ(tabletop::summarizeTimes("z", {}).p95_ms, 0.0);
}

// --------------------------------------- tabletop_segment ---------------------------------------

TEST_F(Tools, SegmentsAnOrganizedPcd)
{
  const auto scene = makeScene();
  const std::string input = in_ + "/scene.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(input, withoutLabels(scene)), 0);
  const std::string labels = out_ + "/labels.pcd", objects = out_ + "/objects.json";
  const RunResult r = segment("--input " + q(input) + " --output " + q(labels) + " --objects " + q(objects));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("table: plane"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("object 1:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("object 2:"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("object 3:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wrote " + labels), std::string::npos) << r.out;
  expectLabelsMatchScene(labels, scene);

  const std::string json = readFile(objects);
  EXPECT_EQ(json.front(), '[');
  EXPECT_NE(json.find("\"label\": 1"), std::string::npos) << json;
  EXPECT_NE(json.find("\"label\": 2"), std::string::npos) << json;
  EXPECT_NE(json.find("\"point_count\""), std::string::npos);
  EXPECT_NE(json.find("\"orientation\""), std::string::npos);
  EXPECT_NE(json.find("\"dimensions\""), std::string::npos);
  EXPECT_NE(json.find("\"aabb_table_frame\""), std::string::npos);
  // the boxes' colors survive: one red, one blue object
  EXPECT_NE(json.find("\"color\": [200, 30, 30]"), std::string::npos) << json;
  EXPECT_NE(json.find("\"color\": [30, 40, 210]"), std::string::npos) << json;
  EXPECT_EQ(listDir(out_), (std::vector<std::string>{"labels.pcd", "objects.json"}));
}

TEST_F(Tools, SegmentsAPly)
{
  const auto scene = makeScene();
  const std::string input = in_ + "/scene.ply";
  ASSERT_EQ(pcl::io::savePLYFileBinary(input, withoutLabels(scene)), 0);
  // PCL's PLY writer keeps the organized layout (camera element) and the NaN points.
  const tabletop::LoadedCloud loaded = tabletop::loadCloud(input);
  ASSERT_EQ(loaded.layout, tabletop::PointLayout::XYZRGB);
  ASSERT_EQ(loaded.width, scene.width);
  ASSERT_EQ(loaded.height, scene.height);
  const std::string labels = out_ + "/labels.pcd";
  const RunResult r = segment(q(input) + " --output " + q(labels));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  pcl::PointCloud<pcl::PointXYZL> out;
  ASSERT_EQ(pcl::io::loadPCDFile(labels, out), 0);
  EXPECT_EQ(out.width, loaded.width);
  EXPECT_EQ(out.height, loaded.height);
  ASSERT_EQ(out.size(), loaded.size());
  std::set<uint32_t> distinct;
  for (const auto& p : out) distinct.insert(p.label);
  EXPECT_TRUE(distinct.count(1) && distinct.count(2)) << "expected objects 1 and 2";
  expectLabelsMatchScene(labels, scene);
}

TEST_F(Tools, PlyOutputReadsBackAsTheSameLabels)
{
  const auto scene = makeScene();
  const std::string input = in_ + "/scene.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(input, withoutLabels(scene)), 0);
  const std::string pcd = out_ + "/labels.pcd", ply = out_ + "/labels.ply";
  ASSERT_EQ(segment(q(input) + " --quiet --output " + q(pcd)).code, 0);
  const RunResult r = segment(q(input) + " --output " + q(ply));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(readFile(ply).compare(0, 4, "ply\n"), 0) << "not a PLY file";
  expectLabelsMatchScene(ply, scene);
  pcl::PointCloud<pcl::PointXYZL> a, b;
  ASSERT_EQ(pcl::io::loadPCDFile(pcd, a), 0);
  ASSERT_EQ(pcl::io::loadPLYFile(ply, b), 0);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(b.width, scene.width);
  EXPECT_EQ(b.height, scene.height);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i].label, b[i].label) << "point " << i;
  // And our own loader reads the labels back too.
  const tabletop::LoadedCloud loaded = tabletop::loadCloud(ply);
  ASSERT_TRUE(loaded.has_labels);
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(loaded.labels[i], a[i].label) << "point " << i;
}

TEST_F(Tools, MeshesWritesOneReadablePlyPerObjectAndJsonHasPrimitives)
{
  const auto scene = makeScene();
  const std::string input = in_ + "/scene.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(input, withoutLabels(scene)), 0);
  const std::string meshes = root_ + "/meshes", objects = out_ + "/objects.json";
  const RunResult r = segment(q(input) + " --meshes " + q(meshes) + " --objects " + q(objects));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(listDir(meshes), (std::vector<std::string>{"scene_object_1.ply", "scene_object_2.ply"}));
  for (const auto& name : listDir(meshes))
  {
    pcl::PolygonMesh mesh;
    ASSERT_EQ(pcl::io::loadPLYFile(meshes + "/" + name, mesh), 0) << name;
    EXPECT_GT(mesh.cloud.width * mesh.cloud.height, 100u) << name;
    EXPECT_GT(mesh.polygons.size(), 100u) << name;
    for (const auto& poly : mesh.polygons)
    {
      ASSERT_EQ(poly.vertices.size(), 3u);
      for (uint32_t v : poly.vertices) ASSERT_LT(v, mesh.cloud.width * mesh.cloud.height);
    }
  }
  // Both objects are boxes standing on the table.
  const std::string json = readFile(objects);
  std::size_t n = 0;
  for (std::size_t at = json.find("\"primitive\": {\"type\": \"box\""); at != std::string::npos;
       at = json.find("\"primitive\": {\"type\": \"box\"", at + 1))
    ++n;
  EXPECT_EQ(n, 2u) << json;
  EXPECT_NE(json.find("\"residual\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"id\": 1"), std::string::npos) << json;
  EXPECT_NE(r.out.find("box "), std::string::npos) << r.out;
}

TEST_F(Tools, BadFilesGiveOneLineErrorsAndWriteNothing)
{
  writeFile(in_ + "/empty.pcd", "");
  writeFile(in_ + "/garbage.pcd", "random text, not a cloud\n");
  writeFile(in_ + "/noxyz.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 2\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1 2\n3 4\n");
  const std::map<std::string, std::string> cases = {
      {"missing.pcd", "No such file or directory"},
      {"empty.pcd", "empty file"},
      {"garbage.pcd", "not a PCD file"},
      {"noxyz.pcd", "no x/y/z fields"},
  };
  const std::string labels = out_ + "/labels.pcd";
  for (const auto& kv : cases)
  {
    const std::string input = in_ + "/" + kv.first;
    const RunResult r = segment("--input " + q(input) + " --output " + q(labels));
    EXPECT_EQ(r.code, 1) << kv.first << ": " << r.err;
    EXPECT_EQ(r.err.rfind("tabletop_segment: " + input + ": ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(kv.second), std::string::npos) << r.err;
    EXPECT_EQ(countLines(r.err), 1u) << r.err;
    EXPECT_TRUE(listDir(out_).empty()) << kv.first;
  }
  // an existing output is left alone
  writeFile(labels, "keep me");
  const RunResult r = segment("--input " + q(in_ + "/garbage.pcd") + " --output " + q(labels));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(readFile(labels), "keep me");
}

TEST_F(Tools, EmptyAndAllNanInputsGiveEmptyResults)
{
  writeFile(in_ + "/zero.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 0\nHEIGHT 1\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 0\nDATA ascii\n");
  writeFile(in_ + "/nan.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 2\n"
            "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA ascii\nnan nan nan\nnan nan nan\nnan nan nan\nnan nan nan\n");
  for (const std::string name : {"zero", "nan"})
  {
    const std::string labels = out_ + "/" + name + "_l.pcd", objects = out_ + "/" + name + "_o.json";
    const RunResult r = segment(q(in_ + "/" + name + ".pcd") + " --output " + q(labels) + " --objects " + q(objects));
    ASSERT_EQ(r.code, 0) << name << ": " << r.out << r.err;
    EXPECT_NE(r.out.find("table: none"), std::string::npos) << r.out;
    EXPECT_EQ(r.out.find("object 1:"), std::string::npos) << r.out;
    pcl::PointCloud<pcl::PointXYZL> out;
    ASSERT_EQ(pcl::io::loadPCDFile(labels, out), 0) << name;
    EXPECT_EQ(out.size(), name == "zero" ? 0u : 4u);
    EXPECT_EQ(out.width, name == "zero" ? 0u : 2u);
    for (const auto& p : out) EXPECT_EQ(p.label, 0u);
    EXPECT_EQ(readFile(objects), "[]\n");
  }
  // a header that declares billions of points: a one-line error, no crash
  writeFile(in_ + "/huge.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 400000000\n"
            "HEIGHT 100\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 40000000000\nDATA binary\nabc");
  const RunResult h = segment(q(in_ + "/huge.pcd") + " --output " + q(out_ + "/h.pcd"));
  EXPECT_EQ(h.code, 1) << h.err;
  EXPECT_EQ(countLines(h.err), 1u) << h.err;
  EXPECT_FALSE(fs::exists(out_ + "/h.pcd"));
}

TEST_F(Tools, UsageAndConfigErrors)
{
  EXPECT_EQ(segment("").code, 2);
  EXPECT_EQ(segment("--bogus x").code, 2);
  EXPECT_EQ(segment("--input").code, 2);
  const RunResult help = segment("--help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("usage:"), std::string::npos);

  const auto scene = makeScene(80, 60);
  const std::string input = in_ + "/scene.pcd";
  ASSERT_EQ(pcl::io::savePCDFileBinary(input, withoutLabels(scene)), 0);
  const std::string bad = root_ + "/bad.yaml";
  writeFile(bad, "clusters:\n  tolerance: -1\n");
  const RunResult r = segment(q(input) + " --config " + q(bad) + " --output " + q(out_ + "/l.pcd"));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("clusters.tolerance"), std::string::npos) << r.err;
  EXPECT_EQ(countLines(r.err), 1u) << r.err;
  EXPECT_TRUE(listDir(out_).empty());

  const RunResult missing = segment(q(input) + " --config " + q(root_ + "/nope.yaml"));
  EXPECT_EQ(missing.code, 2);
  EXPECT_EQ(countLines(missing.err), 1u) << missing.err;

  // a valid config is used
  const std::string good = root_ + "/good.yaml";
  writeFile(good, "tabletop:\n  clusters:\n    min_cluster_size: 100000\n");
  const RunResult g = segment(q(input) + " --config " + q(good));
  EXPECT_EQ(g.code, 0) << g.err;
  EXPECT_EQ(g.out.find("object 1:"), std::string::npos) << "min_cluster_size 100000 leaves no object: " << g.out;
}

TEST_F(Tools, SeveralInputsAndDirectories)
{
  const auto scene = makeScene();
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/a.pcd", withoutLabels(scene)), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/b.pcd", withoutLabels(scene)), 0);
  const RunResult r = segment("--input " + q(in_ + "/a.pcd") + " --input " + q(in_ + "/b.pcd") + " --output " +
                              q(out_ + "/labels") + " --objects " + q(out_ + "/objects"));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("[1/2] a.pcd: 2 objects, "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[2/2] b.pcd: 2 objects, "), std::string::npos) << r.out;
  EXPECT_EQ(listDir(out_ + "/labels"), (std::vector<std::string>{"a_labels.pcd", "b_labels.pcd"}));
  EXPECT_EQ(listDir(out_ + "/objects"), (std::vector<std::string>{"a_objects.json", "b_objects.json"}));
  expectLabelsMatchScene(out_ + "/labels/b_labels.pcd", scene);

  // a directory as input, with one bad file: the others are written, exit 1
  writeFile(in_ + "/c.pcd", "garbage");
  const RunResult d = segment(q(in_) + " --output " + q(out_ + "/dir"));
  EXPECT_EQ(d.code, 1) << d.out << d.err;
  EXPECT_NE(d.out.find("[1/3] a.pcd: 2 objects"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("[2/3] b.pcd: 2 objects"), std::string::npos) << d.out;
  EXPECT_NE(d.err.find("tabletop_segment: " + in_ + "/c.pcd: not a PCD file"), std::string::npos) << d.err;
  EXPECT_EQ(listDir(out_ + "/dir"), (std::vector<std::string>{"a_labels.pcd", "b_labels.pcd"}));
}

// ------------------------------------------ hostile files ------------------------------------------

/// The text with its header line starting with key replaced by line (key and line with no newline).
std::string withHeaderLine(const std::string& file, const std::string& key, const std::string& line)
{
  const std::size_t at = file.rfind("\n" + key + " ", file.find("\nDATA ") + 1);
  if (at == std::string::npos) return file;
  const std::size_t end = file.find('\n', at + 1);
  return file.substr(0, at + 1) + line + file.substr(end);
}

/// The offset of the data in a PCD file (after the DATA line).
std::size_t pcdDataOffset(const std::string& file)
{
  const std::size_t data = file.find("\nDATA ");
  return data == std::string::npos ? std::string::npos : file.find('\n', data + 1) + 1;
}

void putU32(std::string& file, std::size_t at, uint32_t v)
{
  if (at + 4 <= file.size()) std::memcpy(&file[at], &v, 4);
}

/// A shell prefix bounding a child's memory and time, so a reader that allocates what a lying
/// header declares, or loops on it, fails the test instead of the machine.
const std::string kBounded = "ulimit -v 3000000; exec timeout -s KILL 60 ";

TEST_F(Tools, HostileFilesGiveOneLineErrors)
{
  const auto scene = withoutLabels(makeScene(40, 30));
  const std::string ascii = root_ + "/a.pcd", binary = root_ + "/b.pcd", compressed = root_ + "/c.pcd",
                    ply_ascii = root_ + "/a.ply", ply_binary = root_ + "/b.ply";
  ASSERT_EQ(pcl::io::savePCDFileASCII(ascii, scene), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary(binary, scene), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(compressed, scene), 0);
  ASSERT_EQ(pcl::io::savePLYFileASCII(ply_ascii, scene), 0);
  ASSERT_EQ(pcl::io::savePLYFileBinary(ply_binary, scene), 0);
  const std::string a = readFile(ascii), b = readFile(binary), c = readFile(compressed), pa = readFile(ply_ascii),
                    pb = readFile(ply_binary);
  // The originals load (so each mutation below is what makes its file bad).
  for (const std::string& f : {ascii, binary, compressed, ply_ascii, ply_binary})
    EXPECT_EQ(tabletop::loadCloud(f).size(), scene.size()) << f;

  std::map<std::string, std::pair<std::string, std::string>> cases;  // name -> content, expected reason
  {
    std::string m = c;
    putU32(m, pcdDataOffset(m) + 4, 0);
    cases["bc_uncompressed_0.pcd"] = {m, "uncompressed size 0"};
    putU32(m, pcdDataOffset(m) + 4, 0xffffffffu);
    cases["bc_uncompressed_ffffffff.pcd"] = {m, "uncompressed size 4294967295"};
    m = c;
    putU32(m, pcdDataOffset(m), 0xffffffffu);
    cases["bc_compressed_ffffffff.pcd"] = {m, "compressed size 4294967295"};
    m = c;
    const std::size_t off = pcdDataOffset(m);
    for (std::size_t i = off + 8; i < m.size(); ++i) m[i] = static_cast<char>((i * 7919u) >> 3);
    cases["bc_garbage_data.pcd"] = {m, "unreadable PCD data"};
  }
  cases["count_minus_1.pcd"] = {withHeaderLine(b, "COUNT", "COUNT 1 1 -1 1"), "COUNT '-1' is not a count"};
  cases["count_minus_1_ascii.pcd"] = {withHeaderLine(a, "COUNT", "COUNT 1 -1 1 1"), "COUNT '-1' is not a count"};
  cases["size_minus_4.pcd"] = {withHeaderLine(b, "SIZE", "SIZE 4 4 -4 4"), "SIZE '-4' is not a count"};
  cases["size_minus_4_ascii.pcd"] = {withHeaderLine(a, "SIZE", "SIZE -4 4 4 4"), "SIZE '-4' is not a count"};
  cases["size_3.pcd"] = {withHeaderLine(b, "SIZE", "SIZE 4 4 3 4"), "is not 1, 2, 4 or 8"};
  cases["type_q.pcd"] = {withHeaderLine(b, "TYPE", "TYPE F F Q F"), "TYPE Q"};
  cases["fields_short.pcd"] = {withHeaderLine(b, "FIELDS", "FIELDS x y z"), "SIZE has 4 entries for 3 fields"};
  cases["points_1e9.pcd"] = {withHeaderLine(b, "POINTS", "POINTS 1000000000"), "is not WIDTH x HEIGHT"};
  cases["width_1e9.pcd"] = {
      withHeaderLine(withHeaderLine(withHeaderLine(b, "POINTS", "POINTS 1000000000"), "WIDTH", "WIDTH 1000000000"),
                     "HEIGHT", "HEIGHT 1"),
      "truncated PCD data: 1000000000 points"};
  cases["width_1e9_ascii.pcd"] = {
      withHeaderLine(withHeaderLine(withHeaderLine(a, "POINTS", "POINTS 1000000000"), "WIDTH", "WIDTH 1000000000"),
                     "HEIGHT", "HEIGHT 1"),
      "truncated PCD data: 1000000000 points"};
  cases["width_1e9_compressed.pcd"] = {
      withHeaderLine(withHeaderLine(withHeaderLine(c, "POINTS", "POINTS 1000000000"), "WIDTH", "WIDTH 1000000000"),
                     "HEIGHT", "HEIGHT 1"),
      "uncompressed size"};
  cases["width_negative.pcd"] = {withHeaderLine(b, "WIDTH", "WIDTH -40"), "WIDTH '-40' is not a count"};
  cases["width_huge.pcd"] = {withHeaderLine(b, "WIDTH", "WIDTH 99999999999"), "is too large"};
  cases["no_data_line.pcd"] = {b.substr(0, b.find("\nDATA ") + 1), "no DATA line"};
  cases["unknown_line.pcd"] = {withHeaderLine(b, "VIEWPOINT", "VIEWPUNKT 0 0 0 1 0 0 0"), "unknown line"};
  cases["truncated_binary.pcd"] = {b.substr(0, b.size() / 2), "truncated PCD data"};
  cases["truncated_compressed.pcd"] = {c.substr(0, c.size() / 2), "truncated PCD data"};
  // (a third of the ascii lines: enough characters for the check; PCL's reader finds too few lines)
  cases["truncated_ascii.pcd"] = {a.substr(0, a.size() / 3), "PCD data"};
  cases["truncated_ascii_short.pcd"] = {a.substr(0, pcdDataOffset(a) + 100), "truncated PCD data"};
  cases["truncated_header.pcd"] = {b.substr(0, pcdDataOffset(b) / 2), "malformed PCD header"};
  {
    std::string g(4096, '\0');
    for (std::size_t i = 0; i < g.size(); ++i) g[i] = static_cast<char>((i * 2654435761u) >> 13);
    cases["garbage.pcd"] = {g, "not a PCD file"};
    cases["garbage.ply"] = {g, "not a PLY file"};
    cases["garbage_after_magic.ply"] = {"ply\n" + g, "malformed PLY header"};
  }
  auto plyVertex = [](const std::string& f, const std::string& count)
  {
    const std::size_t at = f.find("element vertex ");
    return f.substr(0, at) + "element vertex " + count + f.substr(f.find('\n', at));
  };
  cases["vertex_99999999999.ply"] = {plyVertex(pb, "99999999999"), "element vertex count 99999999999 is too large"};
  cases["vertex_99999999999_ascii.ply"] = {plyVertex(pa, "99999999999"), "is too large"};
  cases["vertex_4e9.ply"] = {plyVertex(pb, "4000000000"), "truncated PLY data"};
  cases["vertex_4e9_ascii.ply"] = {plyVertex(pa, "4000000000"), "truncated PLY data"};
  cases["vertex_minus_1.ply"] = {plyVertex(pb, "-1"), "is not a count"};
  cases["truncated_binary.ply"] = {pb.substr(0, pb.size() / 2), "truncated PLY data"};
  cases["truncated_ascii.ply"] = {pa.substr(0, pa.size() / 3), "truncated PLY data"};
  cases["no_end_header.ply"] = {pb.substr(0, pb.find("end_header")), "no end_header"};
  {
    const std::size_t at = pb.find("property float x");
    cases["property_type.ply"] = {pb.substr(0, at) + "property flaot x" + pb.substr(at + 16), "unknown property type"};
    const std::size_t e = pb.find("element vertex");
    cases["element_without_properties.ply"] = {pb.substr(0, e) + "element junk 1000000000\n" + pb.substr(e),
                                               "has rows but no properties"};
  }

  for (const auto& kv : cases)
  {
    const std::string path = in_ + "/" + kv.first;
    writeFile(path, kv.second.first);
    const std::string expected = kv.second.second;
    // in process: the one-line reason
    std::string reason = "(loaded)";
    try
    {
      tabletop::loadCloud(path);
    }
    catch (const tabletop::CloudIoError& e)
    {
      reason = e.what();
    }
    EXPECT_NE(reason.find(expected), std::string::npos) << kv.first << ": " << reason;
    EXPECT_EQ(reason.find('\n'), std::string::npos) << kv.first << ": " << reason;
    // the tool: exit 1, one line naming the file, nothing written, bounded memory and time
    const RunResult r = run("/bin/sh", "-c " + q(kBounded + "'" + std::string(TABLETOP_SEGMENT_EXE) + "' " + q(path) +
                                                 " --output " + q(out_ + "/l.pcd")));
    EXPECT_EQ(r.code, 1) << kv.first << ": " << r.err;
    EXPECT_EQ(r.err.rfind("tabletop_segment: " + path + ": ", 0), 0u) << kv.first << ": " << r.err;
    EXPECT_EQ(countLines(r.err), 1u) << kv.first << ": " << r.err;
    EXPECT_FALSE(fs::exists(out_ + "/l.pcd")) << kv.first;
  }
}

TEST_F(Tools, HostileHeadersAreCheckedBeforeReading)
{
  // The header check alone, on headers without data: what it accepts and what it declares.
  const std::string header =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 640\n"
      "HEIGHT 480\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 307200\nDATA binary\n";
  const tabletop::PcdHeader h = tabletop::checkPcdHeader(header, header.size() + 307200u * 16u);
  EXPECT_EQ(h.fields, (std::vector<std::string>{"x", "y", "z", "rgb"}));
  EXPECT_EQ(h.points, 307200u);
  EXPECT_EQ(h.point_size, 16u);
  EXPECT_EQ(h.data_offset, header.size());
  EXPECT_THROW(tabletop::checkPcdHeader(header, header.size() + 307200u * 16u - 1), tabletop::CloudIoError);
  // COUNT is optional (1 each); PCD v0.5's COLUMNS is FIELDS
  const std::string v5 = "COLUMNS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n4 5 6\n";
  const tabletop::PcdHeader h5 = tabletop::checkPcdHeader(v5, v5.size());
  EXPECT_EQ(h5.points, 2u);
  EXPECT_EQ(h5.counts, (std::vector<uint64_t>{1, 1, 1}));

  const std::string ply =
      "ply\nformat binary_little_endian 1.0\ncomment x\nelement vertex 10\nproperty float x\nproperty float y\n"
      "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";
  const tabletop::PlyHeader p = tabletop::checkPlyHeader(ply, ply.size() + 10 * 12 + 2);
  ASSERT_EQ(p.elements.size(), 2u);
  EXPECT_EQ(p.elements[0].count, 10u);
  EXPECT_EQ(p.elements[0].min_row_bytes, 12u);
  EXPECT_EQ(p.elements[1].min_row_bytes, 1u);
  EXPECT_THROW(tabletop::checkPlyHeader(ply, ply.size() + 10 * 12 + 1), tabletop::CloudIoError);
}

// ----------------------------------------- tabletop_eval -----------------------------------------

TEST_F(Tools, EvalScoresALabelledDirectory)
{
  const auto scene = makeScene();
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/learn3.pcd", scene), 0);   // boxes
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/learn40.pcd", scene), 0);  // cylinders (by name)
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/unlabelled.pcd", withoutLabels(scene)), 0);
  const std::string csv = out_ + "/eval.csv";
  const RunResult r = eval(q(in_) + " --csv " + q(csv));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("[1/2] learn3.pcd (boxes): P 1.000 R 1.000 F1 1.000 (matches 2, predicted 2, gt 2) over 0 "
                       "under 0"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("[2/2] learn40.pcd (cylinders)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("overall (2 scenes): P 1.000 R 1.000 F1 1.000 (matches 4, predicted 4, gt 4) over 0 under 0"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("F1 by category: boxes 1.000 (1 scenes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cylinders 1.000 (1 scenes"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("median / p95"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  total "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("skipped 1 .pcd files without a label field"), std::string::npos) << r.out;
  const std::string table = readFile(csv);
  EXPECT_EQ(countLines(table), 3u) << table;
  EXPECT_EQ(table.rfind("scene,category,status,", 0), 0u) << table;
  EXPECT_NE(table.find("\nlearn3.pcd,boxes,ok,2,2,2,2,1.0000,1.0000,1.0000,0,0,"), std::string::npos) << table;
  EXPECT_NE(table.find("total_ms"), std::string::npos);

  const RunResult one = eval(q(in_) + " --limit 1");
  EXPECT_EQ(one.code, 0);
  EXPECT_NE(one.out.find("overall (1 scenes)"), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find("learn40"), std::string::npos) << one.out;

  // the same loop, called directly
  const tabletop::EvalReport rep = tabletop::evaluateDataset(in_, tabletop::PipelineParams());
  ASSERT_EQ(rep.scenes.size(), 2u);
  EXPECT_EQ(rep.totals.scenes, 2u);
  EXPECT_DOUBLE_EQ(rep.totals.f1(), 1.0);
  EXPECT_EQ(rep.skipped_unlabelled, 1u);
  ASSERT_FALSE(rep.timings.empty());
  EXPECT_EQ(rep.timings.back().name, "total");
  EXPECT_GT(rep.timings.back().median_ms, 0.0);
}

TEST_F(Tools, EvalErrors)
{
  const RunResult missing = eval(q(root_ + "/no_such_dir"));
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("tabletop_eval: " + root_ + "/no_such_dir: "), std::string::npos) << missing.err;
  EXPECT_EQ(countLines(missing.err), 1u) << missing.err;
  EXPECT_EQ(eval("").code, 2);
  EXPECT_EQ(eval(q(in_) + " --limit zero").code, 2);
  EXPECT_EQ(eval(q(in_)).code, 1);  // no labelled scenes

  const auto scene = makeScene(80, 60);
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/s.pcd", scene), 0);
  const std::string bad = root_ + "/bad.yaml";
  writeFile(bad, "plane:\n  distance_threshold: 7\n");
  const RunResult r = eval(q(in_) + " --config " + q(bad));
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("plane.distance_threshold"), std::string::npos) << r.err;

  // a broken labelled scene is reported, the rest is scored, exit 1
  writeFile(in_ + "/t.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\nWIDTH 100\n"
            "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 100\nDATA binary\nxx");
  const RunResult b = eval(q(in_));
  EXPECT_EQ(b.code, 1) << b.out << b.err;
  EXPECT_NE(b.err.find("tabletop_eval: t.pcd: "), std::string::npos) << b.err;
  EXPECT_NE(b.out.find("overall (1 scenes)"), std::string::npos) << b.out;
}

TEST_F(Tools, EvalReportsHostileFilesAndGoesOn)
{
  const auto scene = makeScene();
  ASSERT_EQ(pcl::io::savePCDFileBinary(in_ + "/good.pcd", scene), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed(root_ + "/c.pcd", scene), 0);
  ASSERT_EQ(pcl::io::savePCDFileBinary(root_ + "/b.pcd", scene), 0);
  const std::string b = readFile(root_ + "/b.pcd"), c = readFile(root_ + "/c.pcd");
  std::string zero = c;
  putU32(zero, pcdDataOffset(zero) + 4, 0);
  writeFile(in_ + "/a_uncompressed_0.pcd", zero);
  writeFile(in_ + "/b_count.pcd", withHeaderLine(b, "COUNT", "COUNT -1 1 1 1 1"));
  writeFile(in_ + "/c_points.pcd",
            withHeaderLine(withHeaderLine(b, "POINTS", "POINTS 1000000000"), "WIDTH", "WIDTH 1000000000"));
  writeFile(in_ + "/d_truncated.pcd", b.substr(0, b.size() - 100));
  const RunResult r = run("/bin/sh", "-c " + q(kBounded + "'" + std::string(TABLETOP_EVAL_EXE) + "' " + q(in_)));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  for (const std::string name : {"a_uncompressed_0.pcd", "b_count.pcd", "c_points.pcd", "d_truncated.pcd"})
    EXPECT_NE(r.err.find("tabletop_eval: " + name + ": "), std::string::npos) << name << ": " << r.err;
  EXPECT_EQ(countLines(r.err), 4u) << r.err;
  EXPECT_NE(r.out.find("[5/5] good.pcd"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("overall (1 scenes): P 1.000 R 1.000 F1 1.000"), std::string::npos) << r.out;
}

}  // namespace
