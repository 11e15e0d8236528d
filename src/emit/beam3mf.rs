//! The lattice skeleton as a 3MF package with the Beam Lattice Extension (3MF Consortium,
//! beam lattice spec 1.2): one object of type `model` whose mesh holds the nodes as
//! vertices, no triangles (allowed for lattice-only objects), and a `<beamlattice>` of
//! beams with their two end radii `r1`/`r2`. Ends are as the lattice's: every beam end is
//! `butt` (flat: a stub's cap, and the seamless continuation at a joint, where two
//! collinear beams of one radius meet), and every node where three or more beams meet —
//! a cell's centre, a connecting node — carries a `<ball>` (`ballmode="mixed"`) of the
//! largest end radius there, the sphere that closes the node as the lattice's smooth node
//! does. The extension is marked required, as the spec demands of producers. lib3mf reads
//! the file in strict mode (tests/lattice.rs).
//!
//! The package is deterministic: fixed entry order, fixed timestamps (1980-01-01), numbers
//! in Rust's shortest round-trip decimal form (never an exponent, which ST_Number allows
//! anyway).

use crate::lattice::skeleton::Skeleton;
use std::fmt::Write as _;
use std::io::Write;

const CORE_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02";
const BEAM_NS: &str = "http://schemas.microsoft.com/3dmanufacturing/beamlattice/2017/02";

/// The model XML of the package (public for tests and for inspection).
pub fn model_xml(skeleton: &Skeleton, name: &str) -> String {
    let mut s = String::with_capacity(64 * (skeleton.nodes.len() + skeleton.beams.len()) + 512);
    // Beams shorter than this are ignored by consumers; we never emit one (every beam is
    // at least a joint offset long), so half the shortest beam is a safe declaration.
    let shortest = (0..skeleton.beams.len())
        .map(|i| skeleton.beam_length(i))
        .fold(f64::INFINITY, f64::min);
    let minlength = if shortest.is_finite() && shortest > 0.0 {
        shortest / 2.0
    } else {
        1e-6
    };
    let radius = skeleton
        .beams
        .iter()
        .map(|b| b.r1.max(b.r2))
        .fold(0.0, f64::max)
        .max(1e-6);
    let _ = write!(
        s,
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" xmlns=\"{CORE_NS}\" xmlns:b=\"{BEAM_NS}\" requiredextensions=\"b\">\n <metadata name=\"Title\">{}</metadata>\n <metadata name=\"Application\">fglc</metadata>\n <resources>\n  <object id=\"1\" type=\"model\" name=\"{} skeleton\">\n   <mesh>\n    <vertices>\n",
        xml_escape(name),
        xml_escape(name)
    );
    for p in &skeleton.nodes {
        let _ = writeln!(
            s,
            "     <vertex x=\"{}\" y=\"{}\" z=\"{}\"/>",
            p[0], p[1], p[2]
        );
    }
    let balls = node_balls(skeleton);
    let ball_radius = balls.iter().map(|b| b.1).fold(0.0, f64::max).max(1e-6);
    let ball_attrs = if balls.is_empty() {
        String::new()
    } else {
        format!(" ballmode=\"mixed\" ballradius=\"{ball_radius}\"")
    };
    let _ = write!(
        s,
        "    </vertices>\n    <b:beamlattice minlength=\"{minlength}\" radius=\"{radius}\" cap=\"butt\"{ball_attrs}>\n     <b:beams>\n"
    );
    for b in &skeleton.beams {
        let _ = writeln!(
            s,
            "      <b:beam v1=\"{}\" v2=\"{}\" r1=\"{}\" r2=\"{}\"/>",
            b.a, b.b, b.r1, b.r2
        );
    }
    s.push_str("     </b:beams>\n");
    if !balls.is_empty() {
        s.push_str("     <b:balls>\n");
        for (v, r) in &balls {
            let _ = writeln!(s, "      <b:ball vindex=\"{v}\" r=\"{r}\"/>");
        }
        s.push_str("     </b:balls>\n");
    }
    s.push_str(
        "    </b:beamlattice>\n   </mesh>\n  </object>\n </resources>\n <build>\n  <item objectid=\"1\"/>\n </build>\n</model>\n",
    );
    s
}

/// The balls of a skeleton: (node, radius) for every node where three or more beams end,
/// of the largest end radius there, in node order.
pub fn node_balls(skeleton: &Skeleton) -> Vec<(u32, f64)> {
    let mut degree = vec![0u32; skeleton.nodes.len()];
    let mut radius = vec![0.0f64; skeleton.nodes.len()];
    for b in &skeleton.beams {
        for (n, r) in [(b.a, b.r1), (b.b, b.r2)] {
            if let (Some(d), Some(x)) = (degree.get_mut(n as usize), radius.get_mut(n as usize)) {
                *d += 1;
                *x = x.max(r);
            }
        }
    }
    (0..skeleton.nodes.len())
        .filter(|&n| degree[n] >= 3 && radius[n] > 0.0)
        .map(|n| (n as u32, radius[n]))
        .collect()
}

fn xml_escape(t: &str) -> String {
    t.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Write the whole package (zip) to `out`.
pub fn write_beam_3mf(skeleton: &Skeleton, name: &str, out: &mut dyn Write) -> std::io::Result<()> {
    crate::mesh::io::write_3mf_package(&model_xml(skeleton, name), out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::skeleton::Beam;

    fn two_beams() -> Skeleton {
        Skeleton {
            nodes: vec![[0.0, 0.0, 0.0], [0.5, 0.5, 0.5], [1.0, 1.0, 1.0]],
            beams: vec![
                Beam {
                    a: 0,
                    b: 1,
                    r1: 0.1,
                    r2: 0.1,
                },
                Beam {
                    a: 1,
                    b: 2,
                    r1: 0.1,
                    r2: 0.15,
                },
            ],
        }
    }

    #[test]
    fn model_holds_vertices_and_beams_with_radii() {
        let xml = model_xml(&two_beams(), "a<b");
        assert!(xml.contains("requiredextensions=\"b\""));
        assert!(xml.contains("<b:beam v1=\"1\" v2=\"2\" r1=\"0.1\" r2=\"0.15\"/>"));
        assert_eq!(xml.matches("<vertex ").count(), 3);
        assert!(xml.contains("a&lt;b skeleton"));
        assert!(!xml.contains("<triangles>"));
    }

    #[test]
    fn nodes_of_three_or_more_beams_get_balls() {
        let mut sk = two_beams();
        assert!(node_balls(&sk).is_empty(), "a joint of two beams has none");
        assert!(!model_xml(&sk, "x").contains("<b:balls>"));
        sk.nodes.push([1.0, 0.0, 0.5]);
        sk.beams.push(Beam {
            a: 1,
            b: 3,
            r1: 0.2,
            r2: 0.05,
        });
        assert_eq!(node_balls(&sk), vec![(1, 0.2)]);
        let xml = model_xml(&sk, "x");
        assert!(xml.contains("ballmode=\"mixed\" ballradius=\"0.2\""));
        assert!(xml.contains("<b:ball vindex=\"1\" r=\"0.2\"/>"));
        assert!(xml.contains("cap=\"butt\""));
    }

    #[test]
    fn package_is_a_deterministic_zip_with_the_three_parts() {
        let mut a = Vec::new();
        write_beam_3mf(&two_beams(), "x", &mut a).expect("writes");
        let mut b = Vec::new();
        write_beam_3mf(&two_beams(), "x", &mut b).expect("writes");
        assert_eq!(a, b);
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(a)).expect("a zip");
        let names: Vec<String> = (0..z.len())
            .map(|i| z.by_index(i).expect("entry").name().to_string())
            .collect();
        assert_eq!(
            names,
            ["[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"]
        );
        let mut model = String::new();
        std::io::Read::read_to_string(
            &mut z.by_name("3D/3dmodel.model").expect("model"),
            &mut model,
        )
        .expect("utf8");
        assert_eq!(model, model_xml(&two_beams(), "x"));
    }
}
