// CGAL comparison harness for `fglc verify`'s self-intersection test (bench/cgal/).
//
// Reads a mesh (any format CGAL's polygon soup reader knows: STL, OFF, OBJ, PLY), merges
// identical points, orients the soup into a Surface_mesh, then times
// PMP::does_self_intersect (and, with --count, PMP::self_intersections, reporting the
// number of intersecting face pairs). Prints one JSON line. Peak memory is the process's
// VmHWM from /proc/self/status.
//
// Usage: cgal_si FILE [--count] [--parallel]
//   --parallel  use CGAL::Parallel_tag (needs CGAL built with TBB: see build.sh)
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/IO/polygon_soup_io.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

typedef CGAL::Exact_predicates_inexact_constructions_kernel K;
typedef K::Point_3 Point;
typedef CGAL::Surface_mesh<Point> Mesh;
namespace PMP = CGAL::Polygon_mesh_processing;

static long vmhwm_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

static double since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: cgal_si FILE [--count] [--parallel]\n");
    return 2;
  }
  bool count = false, parallel = false;
  for (int i = 2; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--count")) count = true;
    if (!std::strcmp(argv[i], "--parallel")) parallel = true;
  }
#ifndef CGAL_LINKED_WITH_TBB
  if (parallel) {
    std::fprintf(stderr, "cgal_si: built without TBB, --parallel is not available\n");
    return 2;
  }
#endif
  auto t0 = std::chrono::steady_clock::now();
  std::vector<Point> points;
  std::vector<std::vector<std::size_t>> polygons;
  if (!CGAL::IO::read_polygon_soup(argv[1], points, polygons)) {
    std::fprintf(stderr, "cgal_si: cannot read %s\n", argv[1]);
    return 2;
  }
  PMP::merge_duplicate_points_in_polygon_soup(points, polygons);
  PMP::orient_polygon_soup(points, polygons);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  points.clear();
  points.shrink_to_fit();
  polygons.clear();
  polygons.shrink_to_fit();
  double load_s = since(t0);

  auto t1 = std::chrono::steady_clock::now();
  std::clock_t c1 = std::clock();
  bool si;
#ifdef CGAL_LINKED_WITH_TBB
  if (parallel)
    si = PMP::does_self_intersect<CGAL::Parallel_tag>(mesh);
  else
#endif
    si = PMP::does_self_intersect<CGAL::Sequential_tag>(mesh);
  double si_s = since(t1);
  double si_cpu_s = double(std::clock() - c1) / CLOCKS_PER_SEC;

  long pairs = -1;
  double count_s = 0;
  if (count) {
    std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> out;
    auto t2 = std::chrono::steady_clock::now();
#ifdef CGAL_LINKED_WITH_TBB
    if (parallel)
      PMP::self_intersections<CGAL::Parallel_tag>(faces(mesh), mesh, std::back_inserter(out));
    else
#endif
      PMP::self_intersections<CGAL::Sequential_tag>(faces(mesh), mesh, std::back_inserter(out));
    count_s = since(t2);
    pairs = (long)out.size();
  }
  std::printf(
      "{\"faces\": %zu, \"vertices\": %zu, \"does_self_intersect\": %s, \"load_s\": %.4f, "
      "\"si_s\": %.4f, \"si_cpu_s\": %.4f, \"pairs\": %ld, \"count_s\": %.4f, \"parallel\": %s, \"vmhwm_kb\": %ld}\n",
      (size_t)num_faces(mesh), (size_t)num_vertices(mesh), si ? "true" : "false", load_s, si_s, si_cpu_s,
      pairs, count_s, parallel ? "true" : "false", vmhwm_kb());
  return 0;
}
