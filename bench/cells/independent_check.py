#!/usr/bin/env python3
"""Independent check of `fglc cell --cell NAME` (every name x P in {4, 6, 8} x diameters
over the map's range): trimesh (watertight, winding, volume, one body, Euler
characteristic), manifold3d (a valid manifold, its genus) and CGAL's exact
self-intersection test (bench/cgal/build/cgal_si, if built).

usage: bench/cells/independent_check.py [FGLC_BINARY] [--diameters N] [--tolerance T]
Needs: pip install trimesh manifold3d numpy; bench/cgal/build.sh for the CGAL column.
Prints one line per cell and a summary; exits 1 if any check fails.
"""
import json, os, re, subprocess, sys, tempfile

import numpy as np
import trimesh
import manifold3d

here = os.path.dirname(os.path.abspath(__file__))
args = [a for a in sys.argv[1:]]
fglc = args[0] if args and not args[0].startswith("--") else os.path.join(here, "..", "..", "target", "release", "fglc")
n_d = int(args[args.index("--diameters") + 1]) if "--diameters" in args else 4
tol = args[args.index("--tolerance") + 1] if "--tolerance" in args else None
cgal = os.path.join(here, "..", "cgal", "build", "cgal_si")
have_cgal = os.path.exists(cgal)


def diameter_range(cell, p):
    # An out-of-range diameter makes fglc print the range it covers.
    r = subprocess.run([fglc, "cell", "--cell", cell, "--sides", str(p), "--diameter", "1000"],
                       capture_output=True, text=True)
    m = re.search(r"range \[([0-9.e-]+), ([0-9.e-]+)\]", r.stderr)
    return 0.02, float(m.group(2))


failed = 0
rows = 0
with tempfile.TemporaryDirectory() as tmp:
    for cell in ["bcc", "bccz", "fcc", "fccz", "octet"]:
        for p in [4, 6, 8]:
            lo, hi = diameter_range(cell, p)
            for i in range(n_d):
                # The range's printed end is rounded to 4 decimals: stay inside it.
                d = lo + (hi - 1e-4 - lo) * i / (n_d - 1)
                out = os.path.join(tmp, f"{cell}_{p}_{i}.obj")
                cmd = [fglc, "cell", "--cell", cell, "--sides", str(p), "--diameter", f"{d:.6f}", "-o", out, "--json"]
                if tol:
                    cmd += ["--tolerance", tol]
                r = subprocess.run(cmd, capture_output=True, text=True)
                if r.returncode != 0:
                    print(f"{cell} P={p} D={d:.4f}: fglc failed: {r.stderr.strip()[:200]}")
                    failed += 1
                    continue
                m = trimesh.load(out, process=True, force="mesh")
                ok_t = bool(m.is_watertight and m.is_winding_consistent and m.is_volume
                            and m.volume > 0 and m.body_count == 1)
                chi = m.euler_number
                mm = manifold3d.Mesh(vert_properties=np.asarray(m.vertices, dtype=np.float32),
                                     tri_verts=np.asarray(m.faces, dtype=np.uint32))
                man = manifold3d.Manifold(mm)
                ok_m = man.status() == manifold3d.Error.NoError and man.genus() == (2 - chi) // 2
                status = "ok" if man.status() == manifold3d.Error.NoError else repr(man.status())
                si = "-"
                ok_c = True
                if have_cgal:
                    c = json.loads(subprocess.run([cgal, out], capture_output=True, text=True).stdout)
                    si = "self-intersects" if c["does_self_intersect"] else "no self-intersection"
                    ok_c = not c["does_self_intersect"] and c["faces"] == len(m.faces)
                ok = ok_t and ok_m and ok_c
                failed += 0 if ok else 1
                rows += 1
                print(f"{cell:5} P={p} D={d:.4f} tris={len(m.faces):6} trimesh={'ok' if ok_t else 'FAIL'} "
                      f"chi={chi} manifold3d={status} genus={man.genus()} cgal={si}"
                      f"{'' if ok else '  <-- FAIL'}")
print(f"{rows - failed} passed, {failed} failed")
sys.exit(1 if failed else 0)
