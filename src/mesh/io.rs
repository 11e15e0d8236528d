//! Mesh file formats. Writers produce bytes; the driver writes them atomically.

use super::Mesh;
use std::io::Write;

/// Binary STL: 80-byte header, triangle count, then per triangle a normal, three vertices
/// (f32) and a zero attribute word. Normals are computed from the (f64) vertices.
pub fn write_stl_binary(mesh: &Mesh, out: &mut impl Write) -> std::io::Result<()> {
    let mut header = [0u8; 80];
    let tag = b"fglc binary STL";
    header[..tag.len()].copy_from_slice(tag);
    out.write_all(&header)?;
    out.write_all(&(mesh.triangles.len() as u32).to_le_bytes())?;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.triangle_points(t);
        let n = super::cross(super::sub(b, a), super::sub(c, a));
        let len = super::norm(n);
        let n = if len > 0.0 {
            [n[0] / len, n[1] / len, n[2] / len]
        } else {
            [0.0; 3]
        };
        for v in [n, a, b, c] {
            for x in v {
                out.write_all(&(x as f32).to_le_bytes())?;
            }
        }
        out.write_all(&[0, 0])?;
    }
    Ok(())
}
