#!/usr/bin/env python3
"""Read a 3MF Beam Lattice package with lib3mf in strict mode and print, as JSON, what a
consumer sees: per mesh object its vertex count, beams (vertex indices, radii, cap modes)
and balls (vertex index, radius), and the reader's warnings. Exit 1 when lib3mf refuses
the file. Used by the skeleton tests (tests/lattice.rs); needs `pip install lib3mf`."""
import json
import sys

import lib3mf


def main(path):
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    try:
        reader.ReadFromFile(path)
    except Exception as e:  # lib3mf raises its own ELib3MFException
        print(json.dumps({"error": str(e)}))
        return 1
    warnings = [reader.GetWarning(i)[1] for i in range(reader.GetWarningCount())]
    objects = []
    it = model.GetMeshObjects()
    while it.MoveNext():
        mesh = it.GetCurrentMeshObject()
        lattice = mesh.BeamLattice()
        caps = {0: "sphere", 1: "hemisphere", 2: "butt"}
        beams = []
        for b in (lattice.GetBeams() if lattice.GetBeamCount() > 0 else []):
            beams.append({
                "v": [b.Indices[0], b.Indices[1]],
                "r": [b.Radii[0], b.Radii[1]],
                "cap": [caps.get(int(b.CapModes[0]), "?"), caps.get(int(b.CapModes[1]), "?")],
            })
        mode, radius = lattice.GetBallOptions()
        balls = [{"v": b.Index, "r": b.Radius}
                 for b in (lattice.GetBalls() if lattice.GetBallCount() > 0 else [])]
        objects.append({
            "vertices": mesh.GetVertexCount(),
            "triangles": mesh.GetTriangleCount(),
            "min_length": lattice.GetMinLength(),
            "beams": beams,
            "ball_mode": int(mode),
            "ball_radius": radius,
            "balls": balls,
        })
    print(json.dumps({"objects": objects, "warnings": warnings}))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
