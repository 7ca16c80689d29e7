// Anchor for bench/extract.py: slice map and band projection of a .bt file with OctoMap itself.
//
// Reads the tree with OcTree::readBinary, then builds each 2D map the way octomap_server's
// update2DMap does: one pass of OctoMap's leaf iterator per map, every leaf taking part paints the
// cells under it (occupied always wins, free only over unknown). Cells are addressed by OctoMap
// keys (it.getIndexKey(), the leaf's minimum corner), not by metric coordinates, so the grid is the
// one mapyard computes (src/mapyard/extraction/project.py):
//   - extent: the tree's metric min/max (getMetricMin/Max), snapped to the voxel faces they are;
//   - a leaf takes part in the band (z_lo, z_hi) if bottom < z_hi and top > z_lo, in the slice at z
//     if bottom <= z < top, compared in key space (z / res + 32768, snapped to a face within 1e-6);
//   - occupied if tree.isNodeOccupied(leaf).
// Maps are written like ROS map_saver (PGM P5: free 254, occupied 0, unknown 205, first row = highest
// y; YAML beside it). Per-step wall times go to stdout as one JSON object, with the peak RSS.
//
// Build: g++ -O2 -std=c++17 bench/octomap_extract.cpp -loctomap -loctomath -o bench/build/octomap_extract
// Usage: octomap_extract FILE.bt --slice Z --band ZLO ZHI --out DIR [--repeat N]

#include <octomap/OcTree.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

constexpr int kTreeDepth = 16;
constexpr int kKeyOffset = 1 << (kTreeDepth - 1);
constexpr double kFaceTolerance = 1e-6;

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// A "VmRSS:" / "VmHWM:" line of /proc/self/status, in kB. VmHWM is this program's own peak RSS;
// getrusage's ru_maxrss is not: Linux carries it over from the forking parent across exec.
long status_kb(const char* field) {
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return -1;
  char line[256];
  long kb = -1;
  const size_t n = std::strlen(field);
  while (std::fgets(line, sizeof line, f)) {
    if (std::strncmp(line, field, n) == 0) {
      kb = std::atol(line + n);
      break;
    }
  }
  std::fclose(f);
  return kb;
}

long getrusage_maxrss_kb() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss;
}

// mapyard's height_to_key: metres to key space, snapped to a voxel face when within tolerance.
double height_to_key(double z, double res) {
  double u = z / res + kKeyOffset;
  double nearest = std::nearbyint(u);
  return std::fabs(u - nearest) <= kFaceTolerance ? nearest : u;
}

// A metric coordinate that lies on a voxel face, as the key of that face; records how far (in voxels)
// it was off the face. getMetricMin/Max are centre -/+ half size in double, so they can miss the
// face by an ulp, and plain coordToKey (floor) of them can then be one voxel off.
int face_key(double coord, double res, double* worst_error) {
  const double u = coord / res;
  const double nearest = std::nearbyint(u);
  *worst_error = std::max(*worst_error, std::fabs(u - nearest));
  return static_cast<int>(nearest) + kKeyOffset;
}

struct Layout {
  int lo_x = 0, lo_y = 0, width = 0, height = 0;
  int naive_lo_x = 0, naive_lo_y = 0, naive_hi_x = 0, naive_hi_y = 0;  // plain coordToKey
  double snap_error = 0.0;
};

Layout layout_of(octomap::OcTree& tree) {
  double min_x, min_y, min_z, max_x, max_y, max_z;
  tree.getMetricMin(min_x, min_y, min_z);  // one leaf pass after a read, cached afterwards
  tree.getMetricMax(max_x, max_y, max_z);
  const double res = tree.getResolution();
  Layout l;
  l.lo_x = face_key(min_x, res, &l.snap_error);
  l.lo_y = face_key(min_y, res, &l.snap_error);
  l.width = face_key(max_x, res, &l.snap_error) - l.lo_x;
  l.height = face_key(max_y, res, &l.snap_error) - l.lo_y;
  l.naive_lo_x = tree.coordToKey(min_x);
  l.naive_lo_y = tree.coordToKey(min_y);
  l.naive_hi_x = tree.coordToKey(max_x);
  l.naive_hi_y = tree.coordToKey(max_y);
  return l;
}

struct Grid {
  Layout layout;
  double resolution = 0.0;
  std::vector<int8_t> data;  // row-major, row 0 = lowest y; -1 unknown, 0 free, 100 occupied
};

// One leaf pass: slice_mode takes leaves with bottom <= u_lo < top, else bottom < u_hi, top > u_lo.
Grid extract(octomap::OcTree& tree, const Layout& layout, double u_lo, double u_hi,
             bool slice_mode) {
  Grid grid;
  grid.layout = layout;
  grid.resolution = tree.getResolution();
  const int width = layout.width;
  grid.data.assign(static_cast<size_t>(width) * layout.height, -1);
  int8_t* cells = grid.data.data();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const int size = 1 << (kTreeDepth - static_cast<int>(it.getDepth()));
    const octomap::OcTreeKey key = it.getIndexKey();
    const int bottom = key[2];
    const int top = bottom + size;
    if (slice_mode ? !(bottom <= u_lo && top > u_lo) : !(bottom < u_hi && top > u_lo)) continue;
    const bool occupied = tree.isNodeOccupied(*it);
    const int c0 = key[0] - layout.lo_x;
    const int r0 = key[1] - layout.lo_y;
    for (int r = r0; r < r0 + size; ++r) {
      int8_t* row = cells + static_cast<size_t>(r) * width;
      for (int c = c0; c < c0 + size; ++c) {
        if (occupied) {
          row[c] = 100;
        } else if (row[c] == -1) {
          row[c] = 0;
        }
      }
    }
  }
  return grid;
}

struct Counts {
  long occupied = 0, free = 0, unknown = 0;
};

Counts count(const Grid& g) {
  Counts c;
  for (int8_t v : g.data) {
    if (v == 100) {
      ++c.occupied;
    } else if (v == 0) {
      ++c.free;
    } else {
      ++c.unknown;
    }
  }
  return c;
}

// map_saver: PGM with the highest y first, then the YAML beside it.
bool write_map(const Grid& g, const std::string& dir, const std::string& stem) {
  const int w = g.layout.width, h = g.layout.height;
  std::vector<unsigned char> pixels(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y) {
    const int8_t* src = g.data.data() + static_cast<size_t>(h - 1 - y) * w;
    unsigned char* dst = pixels.data() + static_cast<size_t>(y) * w;
    for (int x = 0; x < w; ++x) {
      const int8_t v = src[x];
      dst[x] = (v >= 0 && v <= 19) ? 254 : (v >= 65 ? 0 : 205);
    }
  }
  const std::string pgm = dir + "/" + stem + ".pgm";
  FILE* out = std::fopen(pgm.c_str(), "wb");
  if (!out) return false;
  std::fprintf(out, "P5\n# CREATOR: map_saver.cpp %.3f m/pix\n%d %d\n255\n", g.resolution, w, h);
  std::fwrite(pixels.data(), 1, pixels.size(), out);
  if (std::fclose(out) != 0) return false;

  const std::string yaml = dir + "/" + stem + ".yaml";
  out = std::fopen(yaml.c_str(), "w");
  if (!out) return false;
  const double ox = (g.layout.lo_x - kKeyOffset) * g.resolution;
  const double oy = (g.layout.lo_y - kKeyOffset) * g.resolution;
  std::fprintf(out,
               "image: %s.pgm\nresolution: %f\norigin: [%f, %f, %f]\nnegate: 0\n"
               "occupied_thresh: 0.65\nfree_thresh: 0.196\n\n",
               stem.c_str(), g.resolution, ox, oy, 0.0);
  return std::fclose(out) == 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void print_list(const char* name, const std::vector<double>& v, bool last) {
  std::printf("\"%s\": [", name);
  for (size_t i = 0; i < v.size(); ++i) std::printf("%s%.9f", i ? ", " : "", v[i]);
  std::printf("]%s", last ? "" : ", ");
}

int usage(const char* argv0) {
  std::fprintf(stderr, "usage: %s FILE.bt --slice Z --band ZLO ZHI --out DIR [--repeat N]\n", argv0);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  const long start_rss_kb = status_kb("VmRSS:");
  std::string path, out_dir;
  double slice_z = NAN, band_lo = NAN, band_hi = NAN;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--slice" && i + 1 < argc) {
      slice_z = std::atof(argv[++i]);
    } else if (arg == "--band" && i + 2 < argc) {
      band_lo = std::atof(argv[++i]);
      band_hi = std::atof(argv[++i]);
    } else if (arg == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (arg == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
    } else if (path.empty() && arg[0] != '-') {
      path = arg;
    } else {
      return usage(argv[0]);
    }
  }
  if (path.empty() || out_dir.empty() || std::isnan(slice_z) || std::isnan(band_lo) ||
      !(band_hi > band_lo) || repeat < 1) {
    return usage(argv[0]);
  }

  std::vector<double> t_read, t_bounds, t_slice, t_project, t_write, t_total;
  std::unique_ptr<octomap::OcTree> tree;
  Grid slice, project;
  for (int rep = 0; rep < repeat; ++rep) {
    tree.reset();  // free the previous tree outside the timed steps
    const auto t0 = Clock::now();
    tree = std::make_unique<octomap::OcTree>(0.1);
    if (!tree->readBinary(path)) {
      std::fprintf(stderr, "octomap_extract: cannot read %s as a .bt octree\n", path.c_str());
      return 1;
    }
    t_read.push_back(seconds_since(t0));

    const double res = tree->getResolution();
    auto t1 = Clock::now();
    const Layout layout = layout_of(*tree);
    t_bounds.push_back(seconds_since(t1));  // part of the slice step: OctoMap's calcMinMax pass
    const double u = height_to_key(slice_z, res);
    slice = extract(*tree, layout, u, u, true);
    t_slice.push_back(seconds_since(t1));

    t1 = Clock::now();
    project = extract(*tree, layout_of(*tree), height_to_key(band_lo, res),
                      height_to_key(band_hi, res), false);
    t_project.push_back(seconds_since(t1));

    t1 = Clock::now();
    if (!write_map(slice, out_dir, "cpp_slice") || !write_map(project, out_dir, "cpp_project")) {
      std::fprintf(stderr, "octomap_extract: cannot write the maps into %s\n", out_dir.c_str());
      return 1;
    }
    t_write.push_back(seconds_since(t1));
    t_total.push_back(seconds_since(t0));
  }
  const long peak_kb = status_kb("VmHWM:");
  const long rusage_kb = getrusage_maxrss_kb();

  const Layout& l = slice.layout;
  const Counts cs = count(slice), cp = count(project);
  std::printf("{\"file\": \"%s\", \"repeat\": %d, \"resolution\": %.17g, ", path.c_str(), repeat,
              tree->getResolution());
  std::printf("\"leaves\": %zu, \"nodes\": %zu, ", tree->getNumLeafNodes(), tree->size());
  std::printf("\"grid\": {\"width\": %d, \"height\": %d, \"lo_key\": [%d, %d]}, ", l.width,
              l.height, l.lo_x, l.lo_y);
  std::printf("\"extent\": {\"snap_error_voxels\": %.3g, \"coordToKey_lo\": [%d, %d], "
              "\"coordToKey_hi\": [%d, %d]}, ",
              l.snap_error, l.naive_lo_x, l.naive_lo_y, l.naive_hi_x, l.naive_hi_y);
  std::printf("\"counts\": {\"slice\": [%ld, %ld, %ld], \"project\": [%ld, %ld, %ld]}, ",
              cs.occupied, cs.free, cs.unknown, cp.occupied, cp.free, cp.unknown);
  std::printf("\"median\": {\"read\": %.9f, \"slice\": %.9f, \"project\": %.9f, \"write\": %.9f, "
              "\"total\": %.9f}, ",
              median(t_read), median(t_slice), median(t_project), median(t_write),
              median(t_total));
  std::printf("\"samples\": {");
  print_list("read", t_read, false);
  print_list("bounds", t_bounds, false);
  print_list("slice", t_slice, false);
  print_list("project", t_project, false);
  print_list("write", t_write, false);
  print_list("total", t_total, true);
  std::printf("}, \"start_rss_kb\": %ld, \"peak_rss_kb\": %ld, \"getrusage_maxrss_kb\": %ld}\n",
              start_rss_kb, peak_kb, rusage_kb);
  return 0;
}
