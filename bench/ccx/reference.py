#!/usr/bin/env python3
"""Independent FE reference for fglc's analysis: fglc's STL -> TetGen -> CalculiX C3D10.

    bench/ccx/reference.py SPEC.fgl [--meshes 0:1e-3,0:5e-5,0:2e-5,0:1e-5] [--max-dofs 800000]
                           [--solver spooles|iterative-cholesky|iterative-scaling]
                           [--optimize] [--results DIR] [--fglc target/release/fglc]
                           [--keep DIR]

Builds the spec with fglc (its STL is the geometry), meshes that STL with TetGen
(`-pq1.4 -a<max tet volume> -O0 -o2 -Y`: quality tetrahedra, no mesh optimisation unless
--optimize, second order, the surface kept as given; for finer meshes the STL's triangles
are first split in four at their edge midpoints, which keeps the geometry exactly and
refines the surface mesh) at each level,
solves each mesh with CalculiX (`ccx`, quadratic tetrahedra C3D10) under the spec's
conditions, and writes bench/ccx/results/<design>.json with one row per mesh and the
extrapolated value. Plain Python 3 (no numpy).

The problem is the spec's, for specs of this shape (one support, `fix = all`, one load, box
domain; bench/ccx/specs and the shipped paper examples): material from the spec, every
node on the support's selection (a box face or edge) fixed, and the load's total force
* on a face selection (`face(x_max)`): a uniform traction over the material on that face
  (consistent nodal forces of the 6-node faces: corners 0, mid-side nodes a third of the
  face's share each);
* on an edge selection (`edge(x_max, y_min)`): a uniform line load along the material on
  that edge (3-node edges: ends 1/6, middle 2/3 of the edge's share).
fglc shares the force equally over its fine nodes on the selection that touch material:
the same load in the limit. (A line load has a logarithmically infinite compliance in
3D elasticity; on an edge, the compliance is a mesh-dependent figure in both models.)

Figures, as fglc's report defines them (src/analyze/model.rs):
* max_displacement_mm: the largest nodal |u| outside the load zone, the box of the loaded
  nodes grown by one design voxel per axis (face(x_max): x < x_max - voxel);
* compliance: f . u (N mm);
* von_mises_p99_struts_mpa: the volume-weighted 99th percentile of the von Mises stress
  over the material outside the load zone and the support zone (the support's nodes'
  box grown by one voxel; for the x = 0 face and face(x_max): voxel < x < x_max - voxel;
  each C3D10 integration point weighs a quarter of its tetrahedron, classified by the
  tetrahedron's centroid).

Each CalculiX run is `nice -n 10` on one thread; meshes above --max-dofs are skipped.
"""

import argparse
import json
import math
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


AXES = {"x": 0, "y": 1, "z": 2}


def selection(text, block):
    """The `on = face(..)` / `edge(.., ..)` selection of the support or load block named
    `block`, as (axis, side) pairs: face(x_max) -> [(0, "max")], edge(x_max, y_min) ->
    [(0, "max"), (1, "min")]. The harness handles only these two kinds."""
    m = re.search(block + r"\s+\w+\s*\{[^}]*?on\s*=\s*(face|edge)\(([^)]*)\)", text)
    assert m, "harness expects %s on = face(..) or edge(.., ..)" % block
    out = []
    for f in m.group(2).split(","):
        axis, side = f.strip().split("_")
        out.append((AXES[axis], side))
    assert len(out) == (1 if m.group(1) == "face" else 2), m.group(0)
    return out


def spec_values(spec):
    """The few spec numbers the harness needs (one support, one load, box domain)."""
    text = open(spec).read()

    def length(key):
        m = re.search(key + r"\s*=\s*([0-9.eE+-]+)\s*mm", text)
        return float(m.group(1))

    size = re.search(r"size\s*=\s*\[([^\]]*)\]", text).group(1)
    size = [float(v.strip().split()[0]) for v in size.split(",")]
    e = re.search(r"youngs_modulus\s*=\s*([0-9.eE+-]+)\s*(GPa|MPa)", text)
    youngs = float(e.group(1)) * (1000.0 if e.group(2) == "GPa" else 1.0)
    nu = float(re.search(r"poisson_ratio\s*=\s*([0-9.eE+-]+)", text).group(1))
    force = re.search(r"force\s*=\s*\[([^\]]*)\]", text).group(1)
    force = [float(v.strip().split()[0]) for v in force.split(",")]
    assert len(re.findall(r"\bload\s+\w+\s*\{", text)) == 1, "harness expects one load"
    assert len(re.findall(r"\bsupport\s+\w+\s*\{", text)) == 1, "harness expects one support"
    assert re.search(r"fix\s*=\s*all", text), "harness expects fix = all"
    design = re.search(r"design\s+(\w+)", text).group(1)
    return dict(design=design, size=size, voxel=length("voxel"), E=youngs, nu=nu, force=force,
                support=selection(text, "support"), load=selection(text, "load"))


def on_selection(p, sel, size, eps):
    """Whether point p lies on every box face of the selection."""
    return all(abs(p[a] - (size[a] if side == "max" else 0.0)) < eps for a, side in sel)


def zone(points, voxel):
    """The box of `points` grown by one design voxel per axis (inclusive, with a 1e-9 mm
    slack): fglc's load and support zones (src/analyze/model.rs: the selected fine nodes
    dilated by LOAD_ZONE_VOXELS = 1 design voxel; for a face or an edge of the box the
    union of the nodes' boxes is this box)."""
    lo = [min(p[d] for p in points) - voxel - 1e-9 for d in range(3)]
    hi = [max(p[d] for p in points) + voxel + 1e-9 for d in range(3)]
    return lo, hi


def in_box(p, box):
    return all(box[0][d] <= p[d] <= box[1][d] for d in range(3))


def read_stl(path):
    """Binary STL -> (vertices, triangles) with bit-identical vertices merged."""
    data = open(path, "rb").read()
    (n,) = struct.unpack_from("<I", data, 80)
    index, verts, tris = {}, [], []
    for t in range(n):
        vals = struct.unpack_from("<12f", data, 84 + 50 * t)
        tri = []
        for c in range(3):
            p = vals[3 + 3 * c: 6 + 3 * c]
            if p not in index:
                index[p] = len(verts)
                verts.append(p)
            tri.append(index[p])
        tris.append(tri)
    return verts, tris


def split(verts, tris):
    """Each triangle into four at its edge midpoints (shared midpoints shared): the same
    surface with triangles half as large, so the surface mesh refines too under -Y."""
    verts = list(verts)
    mid = {}

    def m(a, b):
        key = (min(a, b), max(a, b))
        if key not in mid:
            pa, pb = verts[a], verts[b]
            mid[key] = len(verts)
            verts.append(tuple((pa[d] + pb[d]) / 2 for d in range(3)))
        return mid[key]

    out = []
    for a, b, c in tris:
        ab, bc, ca = m(a, b), m(b, c), m(c, a)
        out += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
    return verts, out


def write_smesh(path, verts, tris):
    with open(path, "w") as f:
        f.write("%d 3 0 0\n" % len(verts))
        for i, p in enumerate(verts):
            f.write("%d %.9g %.9g %.9g\n" % (i + 1, p[0], p[1], p[2]))
        f.write("%d 0\n" % len(tris))
        for t in tris:
            f.write("3 %d %d %d\n" % (t[0] + 1, t[1] + 1, t[2] + 1))
        f.write("0\n0\n")


def read_tetgen(base):
    nodes = {}
    with open(base + ".node") as f:
        n = int(f.readline().split()[0])
        for _ in range(n):
            v = f.readline().split()
            nodes[int(v[0])] = (float(v[1]), float(v[2]), float(v[3]))
    tets = []
    with open(base + ".ele") as f:
        n, k = [int(v) for v in f.readline().split()[:2]]
        assert k == 10, "TetGen -o2 gives 10-node tetrahedra"
        for _ in range(n):
            v = [int(x) for x in f.readline().split()[1:11]]
            tets.append(v)
    return nodes, tets


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def volume6(p0, p1, p2, p3):
    a, b, c = sub(p1, p0), sub(p2, p0), sub(p3, p0)
    return (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))


# C3D10 mid-side nodes 5..10 sit on the corner pairs (1,2), (2,3), (3,1), (1,4), (2,4), (3,4).
EDGES = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]


def c3d10(nodes, t):
    """TetGen's 10-node tet in CalculiX's order: positive volume, each mid-side node found
    by geometry (not by trusting an ordering convention)."""
    c = t[:4]
    if volume6(*[nodes[i] for i in c]) < 0:
        c = [c[0], c[2], c[1], c[3]]
    mids = t[4:]
    out = list(c)
    for a, b in EDGES:
        pa, pb = nodes[c[a]], nodes[c[b]]
        m = ((pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2)
        best = min(mids, key=lambda i: sum((nodes[i][d] - m[d]) ** 2 for d in range(3)))
        out.append(best)
    return out


def tri_area(p, q, r):
    a, b = sub(q, p), sub(r, p)
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    return 0.5 * math.sqrt(cx * cx + cy * cy + cz * cz)


def load_shares(nodes, els, sv, eps):
    """Each loaded node's share of the load (shares sum to 1) and the loaded measure: a
    face selection is a uniform traction on the material of that face (consistent nodal
    forces of the 6-node faces: corners 0, mid-side nodes a third of the face's share
    each), an edge selection a uniform line load on the material along that edge (3-node
    edges: ends 1/6, middle 2/3 of the edge's share). fglc shares the force equally over
    its fine nodes there that touch material, the same load in the limit."""
    sel, size = sv["load"], sv["size"]
    on = {n: on_selection(p, sel, size, eps) for n, p in nodes.items()}
    parts = []
    if len(sel) == 1:
        # Local faces of C3D10 as (corner, corner, corner, mid, mid, mid) positions.
        faces = [(0, 1, 2, 4, 5, 6), (0, 1, 3, 4, 8, 7), (1, 2, 3, 5, 9, 8),
                 (0, 2, 3, 6, 9, 7)]
        for e in els:
            for f in faces:
                cs = [e[i] for i in f[:3]]
                if all(on[n] for n in cs):
                    mids = [e[i] for i in f[3:]]
                    parts.append((tri_area(*[nodes[n] for n in cs]),
                                  [(n, 1.0 / 3.0) for n in mids]))
    else:
        seen = set()
        for e in els:
            for k, (i, j) in enumerate(EDGES):
                a, b = e[i], e[j]
                if on[a] and on[b] and (min(a, b), max(a, b)) not in seen:
                    seen.add((min(a, b), max(a, b)))
                    length = math.sqrt(sum(c * c for c in sub(nodes[a], nodes[b])))
                    parts.append((length, [(a, 1.0 / 6.0), (b, 1.0 / 6.0),
                                           (e[4 + k], 2.0 / 3.0)]))
    measure = sum(m for m, _ in parts)
    assert measure > 0, "no tetrahedron face or edge on the load's selection"
    share = {}
    for m, ws in parts:
        for n, w in ws:
            share[n] = share.get(n, 0.0) + m / measure * w
    return share, measure


def write_inp(path, sv, nodes, els, solver):
    eps = 1e-6
    force, measure = load_shares(nodes, els, sv, eps)
    fixed = [n for n, p in sorted(nodes.items())
             if on_selection(p, sv["support"], sv["size"], eps)]
    with open(path, "w") as f:
        f.write("*NODE, NSET=NALL\n")
        for n in sorted(nodes):
            p = nodes[n]
            f.write("%d, %.12g, %.12g, %.12g\n" % (n, p[0], p[1], p[2]))
        f.write("*ELEMENT, TYPE=C3D10, ELSET=EALL\n")
        for i, e in enumerate(els):
            f.write("%d, %s\n" % (i + 1, ", ".join(str(v) for v in e)))
        f.write("*NSET, NSET=FIX\n")
        for i in range(0, len(fixed), 8):
            f.write(", ".join(str(v) for v in fixed[i:i + 8]) + "\n")
        f.write("*MATERIAL, NAME=M\n*ELASTIC\n%.9g, %.9g\n" % (sv["E"], sv["nu"]))
        f.write("*SOLID SECTION, ELSET=EALL, MATERIAL=M\n")
        f.write("*BOUNDARY\nFIX, 1, 3, 0.0\n")
        f.write("*STEP\n*STATIC%s\n*CLOAD\n" % SOLVERS[solver])
        for n in sorted(force):
            for d in range(3):
                if sv["force"][d] != 0.0:
                    f.write("%d, %d, %.15g\n" % (n, d + 1, sv["force"][d] * force[n]))
        f.write("*NODE PRINT, NSET=NALL\nU\n*EL PRINT, ELSET=EALL\nS\n*END STEP\n")
    return force, fixed


# --solver: CalculiX's *STATIC SOLVER= (SPOOLES, the default direct solver; or its
# preconditioned CG, for meshes whose factor does not fit in memory).
SOLVERS = {"spooles": "", "iterative-cholesky": ", SOLVER=ITERATIVE CHOLESKY",
           "iterative-scaling": ", SOLVER=ITERATIVE SCALING"}


def read_dat(path):
    disp, stress = {}, []
    mode = None
    for line in open(path):
        low = line.strip().lower()
        if low.startswith("displacements"):
            mode = "u"
            continue
        if low.startswith("stresses"):
            mode = "s"
            continue
        v = line.split()
        if not v:
            continue
        try:
            nums = [float(x) for x in v]
        except ValueError:
            mode = None
            continue
        if mode == "u" and len(nums) == 4:
            disp[int(nums[0])] = nums[1:]
        elif mode == "s" and len(nums) == 8:
            stress.append((int(nums[0]), nums[2:]))
    return disp, stress


def von_mises(s):
    xx, yy, zz, xy, xz, yz = s
    return math.sqrt(max(0.0, 0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2)
                         + 3.0 * (xy * xy + xz * xz + yz * yz)))


def weighted_percentile(pairs, q):
    pairs = sorted(pairs)
    total = sum(w for _, w in pairs)
    acc = 0.0
    for v, w in pairs:
        acc += w
        if acc >= q * total:
            return v
    return pairs[-1][0] if pairs else 0.0


def solve(sv, stl, level, area, work):
    """One TetGen mesh (surface split `level` times) + CalculiX solve; returns the row."""
    verts, tris = read_stl(stl)
    for _ in range(level):
        verts, tris = split(verts, tris)
    base = os.path.join(work, "m")
    write_smesh(base + ".smesh", verts, tris)
    for ext in (".1.node", ".1.ele", ".1.face", ".1.edge"):
        if os.path.exists(base + ext):
            os.remove(base + ext)
    t0 = t0_mesh = time.time()
    # -O0: no mesh optimisation (the benchmark references were made so); --optimize keeps
    # TetGen's default optimisation (flips, smoothing), which removes the flat tetrahedra
    # that -O0 can leave between coplanar input points (strut rings) on large lattices.
    opt = "" if ARGS.optimize else "O0"
    subprocess.run(["nice", "-n", "10", "tetgen", "-pq1.4a%g%so2YQ" % (area, opt),
                    base + ".smesh"], check=True, stdout=subprocess.DEVNULL)
    nodes, tets = read_tetgen(base + ".1")
    els = [c3d10(nodes, t) for t in tets]
    flat = sum(1 for e in els if volume6(*[nodes[n] for n in e[:4]]) <= 1e-12 *
               max(abs(c) for c in sub(nodes[e[0]], nodes[e[1]])) ** 3)
    if flat:
        sys.exit("%d flat tetrahedra in the TetGen mesh (CalculiX rejects them): "
                 "rerun with --optimize" % flat)
    dofs = 3 * len(nodes)
    row = dict(surface_splits=level, surface_triangles=len(tris), max_tet_volume_mm3=area,
               tets=len(els), nodes=len(nodes), dofs=dofs,
               tetgen_s=round(time.time() - t0, 2))
    if ARGS.optimize:
        row["tetgen_optimize"] = True
    if dofs > ARGS.max_dofs:
        row["skipped"] = "above --max-dofs"
        return row
    force, fixed = write_inp(os.path.join(work, "job.inp"), sv, nodes, els, ARGS.solver)
    if ARGS.solver != "spooles":
        row["solver"] = ARGS.solver
    print("tetgen + input file: %.0f s wall" % (time.time() - t0_mesh), file=sys.stderr,
          flush=True)
    t0 = time.time()
    env = dict(os.environ, OMP_NUM_THREADS="1", CCX_NPROC_STIFFNESS="1",
               CCX_NPROC_EQUATION_SOLVER="1")
    r = subprocess.run(["/usr/bin/time", "-v", "nice", "-n", "10", "ccx", "-i", "job"],
                       cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True)
    if r.returncode != 0:
        sys.exit("ccx failed:\n" + r.stdout[-3000:] + r.stderr[-2000:])
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", r.stderr)
    cpu = sum(float(m) for m in re.findall(r"(?:User|System) time \(seconds\): ([0-9.]+)",
                                           r.stderr))
    row.update(ccx_wall_s=round(time.time() - t0, 1), ccx_cpu_s=round(cpu, 1),
               ccx_peak_rss_mb=int(rss.group(1)) // 1024 if rss else None)
    disp, stress = read_dat(os.path.join(work, "job.dat"))
    os.remove(os.path.join(work, "job.dat"))
    voxel = sv["voxel"]
    load_zone = zone([nodes[n] for n in force], voxel)
    support_zone = zone([nodes[n] for n in fixed], voxel)
    row["max_displacement_mm"] = max(math.sqrt(sum(c * c for c in disp[n]))
                                     for n, p in nodes.items() if not in_box(p, load_zone))
    row["compliance"] = sum(sv["force"][d] * force[n] * disp[n][d]
                            for n in force for d in range(3))
    pairs = []
    for e, s in stress:
        el = els[e - 1]
        c = [sum(nodes[n][d] for n in el[:4]) / 4 for d in range(3)]
        if not in_box(c, load_zone) and not in_box(c, support_zone):
            w = abs(volume6(*[nodes[n] for n in el[:4]])) / 24.0
            pairs.append((von_mises(s), w))
    row["von_mises_p99_struts_mpa"] = weighted_percentile(pairs, 0.99)
    return row


def extrapolate(rows, key):
    """C3D10 errors fall like h^2 ~ dofs^(-2/3): Richardson on the two finest rows."""
    done = [r for r in rows if key in r]
    if len(done) < 2:
        return None
    c, f = done[-2], done[-1]
    ratio = (f["dofs"] / c["dofs"]) ** (2.0 / 3.0)
    return f[key] + (f[key] - c[key]) / (ratio - 1.0)


def write_results(sv, report, rows):
    """bench/ccx/results/<design>.json with the rows so far (rewritten after each mesh, so
    a stopped series keeps its finished meshes)."""
    out = dict(design=sv["design"], spec=os.path.relpath(ARGS.spec, ROOT),
               mesh_volume_mm3=report["mesh"]["volume_mm3"],
               mesh_triangles=report["mesh"]["triangles"],
               youngs_modulus_mpa=sv["E"], poisson_ratio=sv["nu"], force_n=sv["force"],
               meshes=rows,
               extrapolated={k: extrapolate(rows, k) for k in
                             ("max_displacement_mm", "compliance",
                              "von_mises_p99_struts_mpa")})
    os.makedirs(ARGS.results, exist_ok=True)
    path = os.path.join(ARGS.results, sv["design"] + ".json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1, sort_keys=True)
        f.write("\n")
    return path


def main():
    global ARGS
    ap = argparse.ArgumentParser()
    ap.add_argument("spec")
    ap.add_argument("--meshes", default="0:1e-3,0:5e-5,0:2e-5,0:1e-5",
                    help="comma-separated SPLITS:MAX_TET_VOLUME (surface splits, mm^3)")
    ap.add_argument("--max-dofs", type=int, default=800000)
    ap.add_argument("--fglc", default=os.path.join(ROOT, "target/release/fglc"))
    ap.add_argument("--keep", default=None, help="keep the work folder here")
    ap.add_argument("--results", default=os.path.join(HERE, "results"),
                    help="folder for <design>.json (default bench/ccx/results)")
    ap.add_argument("--optimize", action="store_true",
                    help="let TetGen optimise the mesh (default -O0)")
    ap.add_argument("--solver", default="spooles", choices=sorted(SOLVERS),
                    help="CalculiX equation solver (default spooles, direct)")
    ARGS = ap.parse_args()
    for tool in ("tetgen", "ccx"):
        if shutil.which(tool) is None:
            sys.exit("%s not found: apt-get install -y tetgen calculix-ccx" % tool)
    sv = spec_values(ARGS.spec)
    work = ARGS.keep or tempfile.mkdtemp(prefix="fglc-ccx-")
    os.makedirs(work, exist_ok=True)
    try:
        run(sv, work)
    finally:
        if not ARGS.keep:
            shutil.rmtree(work)


def run(sv, work):
    """Build the spec, solve each mesh, write the JSON (after each mesh)."""
    subprocess.run([ARGS.fglc, "build", ARGS.spec, "-o", work, "--quiet", "--threads", "1"],
                   check=True)
    stl = os.path.join(work, sv["design"] + ".stl")
    report = json.load(open(os.path.join(work, sv["design"] + ".report.json")))
    rows = []
    print("| surface splits | max tet vol mm3 | tets | DOFs | max disp mm | compliance N mm "
          "| p99 vM struts MPa | ccx wall s | ccx CPU s | peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for m in ARGS.meshes.split(","):
        level, a = int(m.split(":")[0]), float(m.split(":")[1])
        row = solve(sv, stl, level, a, work)
        rows.append(row)
        if "skipped" in row:
            print("| %d | %g | %d | %d | skipped (above --max-dofs) |"
                  % (level, a, row["tets"], row["dofs"]))
            continue
        print("| %d | %g | %d | %d | %.5f | %.5f | %.2f | %s | %s | %s |" % (
            level, a, row["tets"], row["dofs"], row["max_displacement_mm"], row["compliance"],
            row["von_mises_p99_struts_mpa"], row["ccx_wall_s"], row["ccx_cpu_s"],
            row["ccx_peak_rss_mb"]), flush=True)
        path = write_results(sv, report, rows)
    path = write_results(sv, report, rows)
    out = json.load(open(path))
    print("extrapolated (dofs^-2/3 on the two finest):", json.dumps(out["extrapolated"]))
    print("wrote", os.path.relpath(path, ROOT))


if __name__ == "__main__":
    main()
