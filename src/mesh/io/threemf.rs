//! 3MF, core specification: a zip package whose model part (found through
//! `_rels/.rels`, else `3D/3dmodel.model`) holds `<object>`s with a `<mesh>` (vertices and
//! triangles) or `<components>` (other objects under affine transforms), and a `<build>`
//! whose `<item>`s place objects. The `unit` of the model scales coordinates to
//! millimetres. Extensions (materials, beam lattices, slices) are ignored.
//!
//! The XML is read by a small tag scanner: the core mesh schema needs only element names
//! and attributes, and a full XML parser is not among the project's dependencies.

use super::MeshError;
use crate::mesh::Mesh;
use std::collections::BTreeMap;
use std::io::{Read, Write};

/// A model part larger than this after decompression is refused (a zip bomb guard; 4 GiB
/// is far above the 50 M-triangle scale the verifier is planned for).
const MAX_MODEL_BYTES: u64 = 4 << 30;
/// Components may nest; deeper than this is treated as a reference cycle.
const MAX_COMPONENT_DEPTH: usize = 32;

type Transform = [f64; 12];
const IDENTITY: Transform = [1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.];

#[derive(Default)]
struct Object {
    mesh: Mesh,
    components: Vec<(String, Transform)>,
}

pub(crate) fn read_3mf(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| MeshError::new(format!("not a readable 3MF (zip) package: {e}")))?;
    let mut part = "3D/3dmodel.model".to_string();
    if let Ok(rels) = read_part(&mut zip, "_rels/.rels") {
        for tag in Tags::new(&rels) {
            let tag = tag?;
            if tag.name == "Relationship"
                && tag.attr("Type").is_some_and(|t| t.ends_with("/3dmodel"))
            {
                if let Some(t) = tag.attr("Target") {
                    part = t.trim_start_matches('/').to_string();
                }
            }
        }
    }
    let xml = read_part(&mut zip, &part)?;
    parse_model(&xml, &part)
}

fn read_part(
    zip: &mut zip::ZipArchive<std::io::Cursor<&[u8]>>,
    name: &str,
) -> Result<String, MeshError> {
    let file = zip
        .by_name(name)
        .map_err(|e| MeshError::new(format!("the 3MF package has no readable `{name}`: {e}")))?;
    let mut text = String::new();
    file.take(MAX_MODEL_BYTES)
        .read_to_string(&mut text)
        .map_err(|e| {
            MeshError::new(format!(
                "cannot decompress `{name}` in the 3MF package: {e}"
            ))
        })?;
    Ok(text)
}

fn parse_model(xml: &str, part: &str) -> Result<Mesh, MeshError> {
    let err = |msg: String, at: usize| {
        let line = xml.as_bytes()[..at.min(xml.len())]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        MeshError::at_line(format!("in `{part}`: {msg}"), line)
    };
    let mut scale = 1.0;
    let mut objects: BTreeMap<String, Object> = BTreeMap::new();
    let mut items: Vec<(String, Transform)> = Vec::new();
    let mut current: Option<String> = None;
    for tag in Tags::new(xml) {
        let tag = tag.map_err(|e| MeshError {
            message: format!("in `{part}`: {}", e.message),
            ..e
        })?;
        let num = |name: &str| -> Result<f64, MeshError> {
            let v = tag
                .attr(name)
                .ok_or_else(|| err(format!("<{}> has no `{name}`", tag.name), tag.at))?;
            let x: f64 = v
                .trim()
                .parse()
                .map_err(|_| err(format!("`{name}=\"{v}\"` is not a number"), tag.at))?;
            if x.is_finite() {
                Ok(x)
            } else {
                Err(err(format!("`{name}` is {x}, not a finite number"), tag.at))
            }
        };
        let transform = |t: Option<&str>| -> Result<Transform, MeshError> {
            let Some(t) = t else { return Ok(IDENTITY) };
            let v: Vec<f64> = t
                .split_ascii_whitespace()
                .map(|x| x.parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| err(format!("transform `{t}` is not 12 numbers"), tag.at))?;
            <Transform>::try_from(v.as_slice())
                .map_err(|_| err(format!("transform `{t}` is not 12 numbers"), tag.at))
        };
        if tag.closing {
            if tag.name == "object" {
                current = None;
            }
            continue;
        }
        match tag.name {
            "model" => {
                scale = match tag.attr("unit").unwrap_or("millimeter") {
                    "micron" => 1e-3,
                    "millimeter" => 1.0,
                    "centimeter" => 10.0,
                    "inch" => 25.4,
                    "foot" => 304.8,
                    "meter" => 1000.0,
                    u => return Err(err(format!("unknown unit `{u}`"), tag.at)),
                }
            }
            "object" => {
                let id = tag
                    .attr("id")
                    .ok_or_else(|| err("<object> has no `id`".into(), tag.at))?
                    .to_string();
                objects.insert(id.clone(), Object::default());
                current = if tag.self_closing { None } else { Some(id) };
            }
            "vertex" | "triangle" | "component" => {
                let Some(obj) = current.as_ref().and_then(|id| objects.get_mut(id)) else {
                    return Err(err(format!("<{}> outside an <object>", tag.name), tag.at));
                };
                match tag.name {
                    "vertex" => obj.mesh.positions.push([num("x")?, num("y")?, num("z")?]),
                    "triangle" => {
                        let n = obj.mesh.positions.len();
                        let mut t = [0u32; 3];
                        for (k, a) in ["v1", "v2", "v3"].into_iter().enumerate() {
                            let v = num(a)?;
                            if v < 0.0 || v.fract() != 0.0 || v >= n as f64 {
                                return Err(err(
                                    format!("triangle {a}={v} is not one of the {n} vertices defined before it"),
                                    tag.at,
                                ));
                            }
                            t[k] = v as u32;
                        }
                        obj.mesh.triangles.push(t);
                    }
                    _ => {
                        let id = tag
                            .attr("objectid")
                            .ok_or_else(|| err("<component> has no `objectid`".into(), tag.at))?;
                        obj.components
                            .push((id.to_string(), transform(tag.attr("transform"))?));
                    }
                }
            }
            "item" => {
                let id = tag
                    .attr("objectid")
                    .ok_or_else(|| err("<item> has no `objectid`".into(), tag.at))?;
                items.push((id.to_string(), transform(tag.attr("transform"))?));
            }
            _ => {}
        }
    }
    if items.is_empty() {
        // A package without build items is not printable per the core spec; be lenient and
        // take every object once, as slicers do.
        items = objects.keys().map(|k| (k.clone(), IDENTITY)).collect();
    }
    let mut out = Mesh::new();
    for (id, t) in &items {
        instantiate(&objects, id, t, 0, &mut out)
            .map_err(|m| MeshError::new(format!("in `{part}`: {m}")))?;
    }
    for p in &mut out.positions {
        for x in p.iter_mut() {
            *x *= scale;
        }
    }
    Ok(out)
}

fn instantiate(
    objects: &BTreeMap<String, Object>,
    id: &str,
    t: &Transform,
    depth: usize,
    out: &mut Mesh,
) -> Result<(), String> {
    if depth > MAX_COMPONENT_DEPTH {
        return Err(format!(
            "components nest deeper than {MAX_COMPONENT_DEPTH} levels at object {id} (a reference cycle?)"
        ));
    }
    let obj = objects.get(id).ok_or_else(|| {
        format!("a build item or component refers to object {id}, which does not exist")
    })?;
    let off = out.positions.len() as u32;
    out.positions
        .extend(obj.mesh.positions.iter().map(|p| apply(t, *p)));
    out.triangles.extend(
        obj.mesh
            .triangles
            .iter()
            .map(|tr| [tr[0] + off, tr[1] + off, tr[2] + off]),
    );
    for (cid, ct) in &obj.components {
        instantiate(objects, cid, &compose(ct, t), depth + 1, out)?;
    }
    Ok(())
}

/// 3MF transforms act on row vectors: `p' = [x y z 1] · M` with M 4×3 stored row by row.
fn apply(m: &Transform, p: [f64; 3]) -> [f64; 3] {
    if *m == IDENTITY {
        return p;
    }
    let mut q = [0.0; 3];
    for j in 0..3 {
        q[j] = p[0] * m[j] + p[1] * m[3 + j] + p[2] * m[6 + j] + m[9 + j];
    }
    q
}

/// `first` applied, then `then`.
fn compose(first: &Transform, then: &Transform) -> Transform {
    let mut r = [0.0; 12];
    for i in 0..4 {
        for j in 0..3 {
            let mut s = if i == 3 { then[9 + j] } else { 0.0 };
            for k in 0..3 {
                s += first[3 * i + k] * then[3 * k + j];
            }
            r[3 * i + j] = s;
        }
    }
    r
}

/// One XML tag: local name (namespace prefix dropped), attributes, and where it starts.
struct Tag<'a> {
    name: &'a str,
    attrs: Vec<(&'a str, &'a str)>,
    closing: bool,
    self_closing: bool,
    at: usize,
}

impl<'a> Tag<'a> {
    fn attr(&self, name: &str) -> Option<&'a str> {
        self.attrs.iter().find(|a| a.0 == name).map(|a| a.1)
    }
}

struct Tags<'a> {
    xml: &'a str,
    pos: usize,
}

impl<'a> Tags<'a> {
    fn new(xml: &'a str) -> Self {
        Tags { xml, pos: 0 }
    }
}

fn local(name: &str) -> &str {
    name.rsplit_once(':').map_or(name, |(_, l)| l)
}

impl<'a> Iterator for Tags<'a> {
    type Item = Result<Tag<'a>, MeshError>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let rest = &self.xml[self.pos..];
            let start = self.pos + rest.find('<')?;
            let body = &self.xml[start + 1..];
            // Comments, processing instructions and declarations carry no geometry.
            let skip_to = |end: &str| body.find(end).map(|e| start + 1 + e + end.len());
            if body.starts_with("!--") {
                self.pos = skip_to("-->")?;
                continue;
            }
            if body.starts_with("![CDATA[") {
                self.pos = skip_to("]]>")?;
                continue;
            }
            if body.starts_with('?') || body.starts_with('!') {
                self.pos = skip_to(">")?;
                continue;
            }
            let Some(end) = find_tag_end(body) else {
                self.pos = self.xml.len();
                return Some(Err(MeshError::new("an XML tag is not closed")));
            };
            self.pos = start + 1 + end + 1;
            let mut inner = &body[..end];
            let closing = inner.starts_with('/');
            if closing {
                inner = &inner[1..];
            }
            let self_closing = inner.ends_with('/');
            if self_closing {
                inner = &inner[..inner.len() - 1];
            }
            let name_end = inner
                .find(|c: char| c.is_ascii_whitespace())
                .unwrap_or(inner.len());
            let name = local(&inner[..name_end]);
            let mut attrs = Vec::new();
            let mut s = &inner[name_end..];
            loop {
                s = s.trim_start();
                let Some(eq) = s.find('=') else { break };
                let key = local(s[..eq].trim());
                let after = s[eq + 1..].trim_start();
                let Some(q) = after.chars().next().filter(|c| *c == '"' || *c == '\'') else {
                    return Some(Err(MeshError::new(format!(
                        "attribute `{key}` of <{name}> is not quoted"
                    ))));
                };
                let Some(close) = after[1..].find(q) else {
                    return Some(Err(MeshError::new(format!(
                        "attribute `{key}` of <{name}> is not closed"
                    ))));
                };
                attrs.push((key, &after[1..1 + close]));
                s = &after[close + 2..];
            }
            return Some(Ok(Tag {
                name,
                attrs,
                closing,
                self_closing,
                at: start,
            }));
        }
    }
}

/// The index of the `>` ending a tag body, skipping `>` inside quoted attribute values.
fn find_tag_end(body: &str) -> Option<usize> {
    let mut quote: Option<u8> = None;
    for (i, &b) in body.as_bytes().iter().enumerate() {
        match quote {
            Some(q) if b == q => quote = None,
            Some(_) => {}
            None if b == b'"' || b == b'\'' => quote = Some(b),
            None if b == b'>' => return Some(i),
            None => {}
        }
    }
    None
}

const CONTENT_TYPES: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">
 <Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/>
 <Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>
</Types>
"#;

const RELS: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">
 <Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>
</Relationships>
"#;

/// 3MF core: one mesh object in millimetres, built once. Vertices are welded by exact
/// position first (the core spec forbids duplicate vertices in a mesh); coordinates use
/// the shortest round-trip decimal form.
pub(crate) fn write_3mf(mesh: &Mesh, out: &mut dyn Write) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let welded = crate::mesh::weld::weld(mesh);
    let mut model = String::with_capacity(64 * welded.triangles.len() + 1024);
    model.push_str(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<model unit=\"millimeter\" xml:lang=\"en-US\" \
         xmlns=\"http://schemas.microsoft.com/3dmanufacturing/core/2015/02\">\n \
         <metadata name=\"Application\">fglc</metadata>\n <resources>\n  \
         <object id=\"1\" type=\"model\">\n   <mesh>\n    <vertices>\n",
    );
    for p in &welded.positions {
        let _ = writeln!(
            model,
            "     <vertex x=\"{:?}\" y=\"{:?}\" z=\"{:?}\"/>",
            p[0], p[1], p[2]
        );
    }
    model.push_str("    </vertices>\n    <triangles>\n");
    for t in &welded.triangles {
        let _ = writeln!(
            model,
            "     <triangle v1=\"{}\" v2=\"{}\" v3=\"{}\"/>",
            t[0], t[1], t[2]
        );
    }
    model.push_str(
        "    </triangles>\n   </mesh>\n  </object>\n </resources>\n <build>\n  \
         <item objectid=\"1\"/>\n </build>\n</model>\n",
    );
    write_package(&model, out)
}

/// Write a 3MF package (OPC zip: content types, relationships, and `3D/3dmodel.model`
/// holding `model`) to `out`. Shared by the core mesh writer and the beam-lattice writer.
pub(crate) fn write_package(model: &str, out: &mut dyn Write) -> std::io::Result<()> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        // A fixed time stamp keeps the package bytes identical from run to run.
        .last_modified_time(zip::DateTime::default());
    let to_io = |e: zip::result::ZipError| std::io::Error::other(e.to_string());
    for (name, body) in [
        ("[Content_Types].xml", CONTENT_TYPES),
        ("_rels/.rels", RELS),
        ("3D/3dmodel.model", model),
    ] {
        zip.start_file(name, opts).map_err(to_io)?;
        zip.write_all(body.as_bytes())?;
    }
    let bytes = zip.finish().map_err(to_io)?.into_inner();
    out.write_all(&bytes)
}
