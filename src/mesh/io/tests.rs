//! Round trips through every writer and reader, format sniffing, and malformed inputs.

use super::*;
use crate::mesh::weld::weld;

/// A unit tetrahedron, outward, with coordinates exact in f32 (binary STL stores f32).
fn tetra() -> Mesh {
    Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.5, 0.0, 0.0],
            [0.0, 1.25, 0.0],
            [0.0, 0.0, -0.75],
        ],
        triangles: vec![[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]],
    }
}

fn round_trip(format: MeshFormat, name: &str) -> Mesh {
    let mut bytes = Vec::new();
    write_mesh(&tetra(), format, &mut bytes).expect("writes");
    read_mesh(&bytes, name).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn every_writer_reads_back() {
    for (f, name) in [
        (MeshFormat::Stl, "a.stl"),
        (MeshFormat::Obj, "a.obj"),
        (MeshFormat::Ply, "a.ply"),
        (MeshFormat::ThreeMf, "a.3mf"),
    ] {
        assert_eq!(weld(&round_trip(f, name)), tetra(), "{name}");
    }
}

#[test]
fn three_mf_is_deterministic_and_has_no_duplicate_vertices() {
    let soup = {
        let t = tetra();
        let mut m = Mesh::new();
        for tri in &t.triangles {
            let i = m.positions.len() as u32;
            m.positions.extend(tri.map(|v| t.positions[v as usize]));
            m.triangles.push([i, i + 1, i + 2]);
        }
        m
    };
    let mut a = Vec::new();
    let mut b = Vec::new();
    write_mesh(&soup, MeshFormat::ThreeMf, &mut a).unwrap();
    write_mesh(&soup, MeshFormat::ThreeMf, &mut b).unwrap();
    assert_eq!(a, b);
    let back = read_mesh(&a, "x.3mf").unwrap();
    assert_eq!(back.positions.len(), 4);
}

/// A tetrahedron whose coordinates are not f32 values, two of its corners 1e-12 mm apart
/// (one f32 after rounding), so that rounding moves every vertex and merges two.
fn tetra_off_f32() -> Mesh {
    let mut m = tetra();
    for p in &mut m.positions {
        *p = p.map(|x| x + 0.1);
    }
    m.positions.push([1.6 + 1e-12, 0.1, 0.1]);
    m.triangles[3] = [4, 3, 2];
    m
}

#[test]
fn round_to_f32_is_what_stl_stores_and_merges_coinciding_vertices() {
    let mut r = tetra_off_f32();
    assert!(r.round_to_f32() > 0);
    assert_eq!(
        r.positions.len(),
        4,
        "the two corners one f32 apart are one vertex"
    );
    assert!(r.positions.iter().flatten().all(|&x| x as f32 as f64 == x));
    let again = r.clone();
    assert_eq!(r.round_to_f32(), 0, "idempotent");
    assert_eq!(r, again);
    let mut stl = Vec::new();
    write_mesh(&tetra_off_f32(), MeshFormat::Stl, &mut stl).unwrap();
    assert_eq!(weld(&read_mesh(&stl, "a.stl").unwrap()), r);
}

#[test]
fn three_mf_carries_the_stl_vertices_bit_for_bit() {
    let m = tetra_off_f32();
    let mut stl = Vec::new();
    let mut three = Vec::new();
    write_mesh(&m, MeshFormat::Stl, &mut stl).unwrap();
    write_mesh(&m, MeshFormat::ThreeMf, &mut three).unwrap();
    let a = weld(&read_mesh(&stl, "a.stl").unwrap());
    let b = weld(&read_mesh(&three, "a.3mf").unwrap());
    let bits =
        |m: &Mesh| -> Vec<[u64; 3]> { m.positions.iter().map(|p| p.map(f64::to_bits)).collect() };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.triangles, b.triangles);
}

#[test]
fn ascii_stl_and_binary_stl_starting_with_solid() {
    let text = b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n";
    let m = read_mesh(text, "t.STL").unwrap();
    assert_eq!(m.triangles.len(), 1);
    assert_eq!(m.positions[1], [1.0, 0.0, 0.0]);
    // A binary file whose header says `solid`.
    let mut bin = Vec::new();
    write_mesh(&tetra(), MeshFormat::Stl, &mut bin).unwrap();
    bin[..5].copy_from_slice(b"solid");
    assert_eq!(read_mesh(&bin, "b.stl").unwrap().triangles.len(), 4);
}

#[test]
fn ply_ascii_with_extra_properties_and_quads() {
    let text = b"ply\nformat ascii 1.0\ncomment x\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nproperty float quality\nend_header\n0 0 0 9\n1 0 0 9\n1 1 0 9\n0 1 0 9\n4 0 1 2 3 0.5\n";
    let m = read_mesh(text, "q.ply").unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
}

#[test]
fn off_and_obj_variants() {
    let off = b"OFF\n# comment\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3 255 0 0\n";
    assert_eq!(read_mesh(off, "a.off").unwrap().triangles.len(), 2);
    let obj = b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf -4//1 -2//1 -1//1\n";
    let m = read_mesh(obj, "a.obj").unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
}

fn err(bytes: &[u8], name: &str) -> MeshError {
    match read_mesh(bytes, name) {
        Ok(m) => panic!("{name} read as {} triangles", m.triangles.len()),
        Err(e) => e,
    }
}

#[test]
fn malformed_inputs_say_where() {
    let mut bin = Vec::new();
    write_mesh(&tetra(), MeshFormat::Stl, &mut bin).unwrap();
    let e = err(&bin[..bin.len() - 7], "t.stl");
    assert!(e.message.contains("truncated"), "{e}");
    assert_eq!(e.at, Some(Location::Byte(bin.len() as u64 - 7)));
    let mut lying = bin.clone();
    lying[80] = 5;
    let e = err(&lying, "t.stl");
    assert!(e.message.contains("says 5 triangles"), "{e}");
    let mut nan = bin.clone();
    nan[84 + 12..84 + 16].copy_from_slice(&f32::NAN.to_le_bytes());
    assert_eq!(err(&nan, "t.stl").at, Some(Location::Byte(96)));
    let e = err(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "a.obj");
    assert_eq!(e.at, Some(Location::Line(4)));
    let e = err(b"v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "a.obj");
    assert_eq!(e.at, Some(Location::Line(2)));
    assert!(err(b"", "a.stl").message.contains("empty"));
    let mut zero = vec![0u8; 84];
    zero[..4].copy_from_slice(b"fglc");
    assert!(err(&zero, "z.stl").message.contains("no triangle"));
    assert!(err(b"v 0 0 0\n", "a.obj").message.contains("no triangle"));
    let e = err(b"OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "a.off");
    assert_eq!(e.at, Some(Location::Line(6)));
    let e = err(b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n\0\0", "a.ply");
    assert!(e.message.contains("truncated"), "{e}");
    assert!(err(b"not a zip", "a.3mf").message.contains("zip"));
    assert!(err(b"whatever", "a.xyz")
        .message
        .contains("unknown mesh format"));
}

/// A part past the limit is refused, whether its entry declares the size or hides it
/// (declared small, inflating to more): never cut silently.
#[test]
fn three_mf_part_limit_by_declared_and_inflated_size() {
    let mut bytes = Vec::new();
    write_mesh(&tetra(), MeshFormat::ThreeMf, &mut bytes).unwrap();
    let full = super::threemf::read_3mf_limited(&bytes, 1 << 20).expect("within the limit");
    assert_eq!(full.triangles.len(), 4);
    let e = super::threemf::read_3mf_limited(&bytes, 200).expect_err("declared size");
    assert!(e.message.contains("declares"), "{e}");
    // Lower every size field that holds the model's inflated size: the entry now hides it.
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(&bytes[..])).unwrap();
    let size = zip.by_name("3D/3dmodel.model").unwrap().size() as u32;
    drop(zip);
    let mut hidden = bytes.clone();
    for i in 0..hidden.len() - 4 {
        if hidden[i..i + 4] == size.to_le_bytes() {
            hidden[i..i + 4].copy_from_slice(&100u32.to_le_bytes());
        }
    }
    match super::threemf::read_3mf_limited(&hidden, 200) {
        Ok(m) => panic!(
            "read {} triangles from a part larger than the limit",
            m.triangles.len()
        ),
        Err(e) => assert!(!e.message.contains("no triangle"), "{e}"),
    }
}
