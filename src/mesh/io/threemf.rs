//! 3MF, core specification: a zip package whose model part (found through
//! `_rels/.rels`, else `3D/3dmodel.model`) holds `<object>`s with a `<mesh>` (vertices and
//! triangles) or `<components>` (other objects under affine transforms), and a `<build>`
//! whose `<item>`s place objects. The `unit` of the model scales coordinates to
//! millimetres. Extensions (materials, beam lattices, slices) are ignored.
//!
//! The XML is read by quick-xml as a stream straight out of the inflating zip entry, so
//! the model text is never held in memory: a well-formedness error (an unclosed comment, a
//! mismatched end tag, a bad character reference) is an error with its line, and attribute
//! values are unescaped (`&#49;` is `1`). Limits, each an error rather than a silent cut:
//! the inflated size of a part (by the size its zip entry declares and by the bytes it
//! really inflates to), the nesting of components, and the triangles the build items
//! instantiate in all ([`super::MAX_TRIANGLES`]), counted before any is made. Coordinates
//! are checked to be finite after the transforms and the unit are applied.

use super::{shown, MeshError, MAX_TRIANGLES};
use crate::mesh::Mesh;
use quick_xml::events::{BytesStart, Event};
use std::collections::BTreeMap;
use std::io::{BufRead, Read, Write};

/// A part larger than this once inflated is refused (a zip bomb guard, far above the
/// XML of the largest mesh the verifier is sized for).
pub(crate) const MAX_PART_BYTES: u64 = 4 << 30;
/// Components may nest; deeper than this is treated as a reference cycle.
const MAX_COMPONENT_DEPTH: usize = 32;

type Transform = [f64; 12];
const IDENTITY: Transform = [1., 0., 0., 0., 1., 0., 0., 0., 1., 0., 0., 0.];

#[derive(Default)]
struct Object {
    mesh: Mesh,
    components: Vec<(String, Transform)>,
    /// Line of its `<object>` tag, for messages.
    line: usize,
}

type Zip<'a> = zip::ZipArchive<std::io::Cursor<&'a [u8]>>;

pub(crate) fn read_3mf(bytes: &[u8]) -> Result<Mesh, MeshError> {
    read_3mf_limited(bytes, MAX_PART_BYTES)
}

/// `read_3mf` with another part size limit (tests use a small one).
pub(crate) fn read_3mf_limited(bytes: &[u8], limit: u64) -> Result<Mesh, MeshError> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| MeshError::new(format!("not a readable 3MF (zip) package: {e}")))?;
    let part = model_part_name(&mut zip, limit)?;
    let model = with_part(&mut zip, &part, limit, |r| parse_model(r, &part))?;
    model.instantiate(&part)
}

/// The model part's name: the target of the `3dmodel` relationship in `_rels/.rels`, or
/// the conventional name when the package has no readable relationships.
fn model_part_name(zip: &mut Zip, limit: u64) -> Result<String, MeshError> {
    let mut part = "3D/3dmodel.model".to_string();
    if zip.by_name("_rels/.rels").is_err() {
        return Ok(part);
    }
    with_part(zip, "_rels/.rels", limit, |r| {
        let mut xml = XmlStream::new(r, "_rels/.rels");
        let mut buf = Vec::new();
        loop {
            let e = match xml.step(&mut buf)? {
                Step::End => return Ok(()),
                Step::Open(e, _) if e.local_name().as_ref() == b"Relationship" => e,
                _ => continue,
            };
            let ty = xml.attr(&e, "Type")?;
            if ty.as_deref().is_some_and(|t| t.ends_with("/3dmodel")) {
                if let Some(t) = xml.attr(&e, "Target")? {
                    part = t.trim_start_matches('/').to_string();
                }
            }
        }
    })?;
    Ok(part)
}

/// Open part `name` and hand `read` a buffered reader of its inflated bytes, refusing a
/// part that declares or inflates to more than `limit` bytes ([`MAX_PART_BYTES`]).
fn with_part<T>(
    zip: &mut Zip,
    name: &str,
    limit: u64,
    read: impl FnOnce(&mut dyn BufRead) -> Result<T, MeshError>,
) -> Result<T, MeshError> {
    let file = zip.by_name(name).map_err(|e| {
        MeshError::new(format!(
            "the 3MF package has no readable `{}`: {e}",
            shown(name.as_bytes())
        ))
    })?;
    if file.size() > limit {
        return Err(too_large(name, file.size(), limit, "declares"));
    }
    let mut limited = Limited {
        inner: file,
        left: limit,
        exceeded: false,
    };
    let r = {
        let mut buffered = std::io::BufReader::with_capacity(1 << 16, &mut limited);
        read(&mut buffered)
    };
    if limited.exceeded {
        return Err(too_large(name, limit, limit, "inflates to more than"));
    }
    r
}

fn too_large(name: &str, size: u64, limit: u64, how: &str) -> MeshError {
    MeshError::new(format!(
        "`{}` in the 3MF package {how} {size} bytes; fglc reads parts of at most {limit} bytes",
        shown(name.as_bytes())
    ))
}

/// A reader that fails once more than `left` bytes have come through.
struct Limited<R> {
    inner: R,
    left: u64,
    exceeded: bool,
}

impl<R: Read> Read for Limited<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n as u64 > self.left {
            self.exceeded = true;
            return Err(std::io::Error::other("the part is larger than the limit"));
        }
        self.left -= n as u64;
        Ok(n)
    }
}

/// A `BufRead` that counts the lines of what the XML reader has consumed, so an event can
/// be placed at the line where it ends.
struct LineCounting<'r> {
    inner: &'r mut dyn BufRead,
    newlines: usize,
}

impl Read for LineCounting<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.newlines += buf[..n].iter().filter(|&&b| b == b'\n').count();
        Ok(n)
    }
}

impl BufRead for LineCounting<'_> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }
    fn consume(&mut self, amt: usize) {
        if let Ok(b) = self.inner.fill_buf() {
            let amt = amt.min(b.len());
            self.newlines += b[..amt].iter().filter(|&&c| c == b'\n').count();
        }
        self.inner.consume(amt);
    }
}

/// One step of the model stream: an element's start (`true` when it is empty, `<a/>`), an
/// end tag (its local name), something without geometry, or the end of the document.
enum Step<'b> {
    Open(BytesStart<'b>, bool),
    Close(Vec<u8>),
    Skip,
    End,
}

/// quick-xml over one part, with the line of the current event and the open elements.
struct XmlStream<'r> {
    reader: quick_xml::Reader<LineCounting<'r>>,
    line: usize,
    depth: usize,
    part: String,
}

impl<'r> XmlStream<'r> {
    fn new(inner: &'r mut dyn BufRead, part: &str) -> Self {
        let mut reader = quick_xml::Reader::from_reader(LineCounting { inner, newlines: 0 });
        reader.config_mut().check_end_names = true;
        XmlStream {
            reader,
            line: 1,
            depth: 0,
            part: part.to_string(),
        }
    }

    fn error(&self, msg: impl std::fmt::Display) -> MeshError {
        MeshError::at_line(
            format!("in `{}`: {msg}", shown(self.part.as_bytes())),
            self.line,
        )
    }

    /// The next step. Text, comments, CDATA, processing instructions and declarations
    /// carry no geometry and are skipped; a document that ends inside an element is an
    /// error (a truncated part).
    fn step<'b>(&mut self, buf: &'b mut Vec<u8>) -> Result<Step<'b>, MeshError> {
        buf.clear();
        let ev = self.reader.read_event_into(buf);
        self.line = self.reader.get_ref().newlines + 1;
        let ev = ev.map_err(|e| {
            self.error(format!(
                "the XML is not well-formed: {}",
                shown(e.to_string().as_bytes())
            ))
        })?;
        Ok(match ev {
            Event::Start(e) => {
                self.depth += 1;
                Step::Open(e, false)
            }
            Event::Empty(e) => Step::Open(e, true),
            Event::End(e) => {
                self.depth = self.depth.saturating_sub(1);
                Step::Close(e.local_name().as_ref().to_vec())
            }
            Event::Eof if self.depth > 0 => {
                return Err(self.error("the XML ends inside an element that is not closed"))
            }
            Event::Eof => Step::End,
            _ => Step::Skip,
        })
    }

    /// The unescaped value of attribute `name` (local name) of `e`.
    fn attr(&self, e: &BytesStart, name: &str) -> Result<Option<String>, MeshError> {
        for a in e.attributes() {
            let a = a.map_err(|err| {
                self.error(format!(
                    "a malformed attribute in <{}>: {}",
                    shown(e.local_name().as_ref()),
                    shown(err.to_string().as_bytes())
                ))
            })?;
            if a.key.local_name().as_ref() == name.as_bytes() {
                let v = a.unescape_value().map_err(|err| {
                    self.error(format!(
                        "attribute `{name}` of <{}>: {}",
                        shown(e.local_name().as_ref()),
                        shown(err.to_string().as_bytes())
                    ))
                })?;
                return Ok(Some(v.into_owned()));
            }
        }
        Ok(None)
    }

    fn required(&self, e: &BytesStart, name: &str) -> Result<String, MeshError> {
        self.attr(e, name)?.ok_or_else(|| {
            self.error(format!(
                "<{}> has no `{name}`",
                shown(e.local_name().as_ref())
            ))
        })
    }

    /// A finite number in attribute `name`.
    fn number(&self, e: &BytesStart, name: &str) -> Result<f64, MeshError> {
        let v = self.required(e, name)?;
        let x: f64 = v.trim().parse().map_err(|_| {
            self.error(format!(
                "`{name}=\"{}\"` is not a number",
                shown(v.as_bytes())
            ))
        })?;
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.error(format!("`{name}` is {x}, not a finite number")))
        }
    }

    /// The `transform` attribute (12 finite numbers), identity when absent.
    fn transform(&self, e: &BytesStart) -> Result<Transform, MeshError> {
        let Some(t) = self.attr(e, "transform")? else {
            return Ok(IDENTITY);
        };
        let bad = || {
            self.error(format!(
                "transform `{}` is not 12 numbers",
                shown(t.as_bytes())
            ))
        };
        let v: Vec<f64> = t
            .split_ascii_whitespace()
            .map(|x| x.parse::<f64>().ok().filter(|x| x.is_finite()))
            .collect::<Option<_>>()
            .ok_or_else(bad)?;
        <Transform>::try_from(v.as_slice()).map_err(|_| bad())
    }
}

/// The model part as read: unit scale, objects by id, build items.
struct Model {
    scale: f64,
    objects: BTreeMap<String, Object>,
    items: Vec<(String, Transform)>,
}

fn parse_model(r: &mut dyn BufRead, part: &str) -> Result<Model, MeshError> {
    let mut xml = XmlStream::new(r, part);
    let mut model = Model {
        scale: 1.0,
        objects: BTreeMap::new(),
        items: Vec::new(),
    };
    let mut current: Option<String> = None;
    let mut buf = Vec::new();
    loop {
        let (e, empty) = match xml.step(&mut buf)? {
            Step::End => break,
            Step::Skip => continue,
            Step::Close(name) => {
                if name == b"object" {
                    current = None;
                }
                continue;
            }
            Step::Open(e, empty) => (e, empty),
        };
        match e.local_name().as_ref() {
            b"model" => model.scale = unit_scale(&xml, &e)?,
            b"object" => {
                let id = xml.required(&e, "id")?;
                if let Some(first) = model.objects.get(&id) {
                    return Err(xml.error(format!(
                        "object id `{}` is defined twice (first at line {})",
                        shown(id.as_bytes()),
                        first.line
                    )));
                }
                let obj = Object {
                    line: xml.line,
                    ..Object::default()
                };
                model.objects.insert(id.clone(), obj);
                current = if empty { None } else { Some(id) };
            }
            name @ (b"vertex" | b"triangle" | b"component") => {
                let Some(obj) = current.as_ref().and_then(|id| model.objects.get_mut(id)) else {
                    return Err(xml.error(format!("<{}> outside an <object>", shown(name))));
                };
                match name {
                    b"vertex" => {
                        let p = [
                            xml.number(&e, "x")?,
                            xml.number(&e, "y")?,
                            xml.number(&e, "z")?,
                        ];
                        obj.mesh.positions.push(p);
                    }
                    b"triangle" => {
                        let n = obj.mesh.positions.len();
                        let mut t = [0u32; 3];
                        for (k, a) in ["v1", "v2", "v3"].into_iter().enumerate() {
                            let v = xml.number(&e, a)?;
                            if v < 0.0 || v.fract() != 0.0 || v >= n as f64 {
                                return Err(xml.error(format!(
                                    "triangle {a}={v} is not one of the {n} vertices defined before it"
                                )));
                            }
                            t[k] = v as u32;
                        }
                        obj.mesh.triangles.push(t);
                    }
                    _ => {
                        let id = xml.required(&e, "objectid")?;
                        let t = xml.transform(&e)?;
                        obj.components.push((id, t));
                    }
                }
            }
            b"item" => {
                let id = xml.required(&e, "objectid")?;
                let t = xml.transform(&e)?;
                model.items.push((id, t));
            }
            _ => {}
        }
    }
    Ok(model)
}

fn unit_scale(xml: &XmlStream, e: &BytesStart) -> Result<f64, MeshError> {
    let unit = xml.attr(e, "unit")?;
    Ok(match unit.as_deref().unwrap_or("millimeter") {
        "micron" => 1e-3,
        "millimeter" => 1.0,
        "centimeter" => 10.0,
        "inch" => 25.4,
        "foot" => 304.8,
        "meter" => 1000.0,
        u => return Err(xml.error(format!("unknown unit `{}`", shown(u.as_bytes())))),
    })
}

impl Model {
    /// The build: every item's object with its components, transformed and scaled to mm,
    /// after counting the triangles that makes (components can repeat an object many
    /// times from a few bytes of XML).
    fn instantiate(mut self, part: &str) -> Result<Mesh, MeshError> {
        let at_part = |m: String| MeshError::new(format!("in `{}`: {m}", shown(part.as_bytes())));
        if self.items.is_empty() {
            // A package without build items is not printable per the core spec; be lenient
            // and take every object once, as slicers do.
            self.items = self.objects.keys().map(|k| (k.clone(), IDENTITY)).collect();
        }
        let total = self.count_triangles().map_err(at_part)?;
        if total > MAX_TRIANGLES as u64 {
            return Err(at_part(format!(
                "the build instantiates {total} triangles (components repeat objects), more than the {MAX_TRIANGLES} fglc reads"
            )));
        }
        let mut out = Mesh::new();
        out.triangles
            .try_reserve_exact(total as usize)
            .map_err(|_| at_part(format!("not enough memory for {total} triangles")))?;
        // Depth-first, pre-order: an object's own mesh, then its components in order.
        let mut stack: Vec<(&str, Transform)> = Vec::new();
        for (id, t) in &self.items {
            stack.push((id, *t));
            while let Some((id, t)) = stack.pop() {
                let Some(obj) = self.objects.get(id) else {
                    return Err(at_part(missing(id)));
                };
                let off = out.positions.len() as u32;
                out.positions
                    .extend(obj.mesh.positions.iter().map(|p| apply(&t, *p)));
                out.triangles.extend(
                    obj.mesh
                        .triangles
                        .iter()
                        .map(|tr| [tr[0] + off, tr[1] + off, tr[2] + off]),
                );
                for (cid, ct) in obj.components.iter().rev() {
                    stack.push((cid, compose(ct, &t)));
                }
            }
        }
        for p in &mut out.positions {
            for x in p.iter_mut() {
                *x *= self.scale;
            }
        }
        if let Some(v) = out
            .positions
            .iter()
            .position(|p| !p.iter().all(|x| x.is_finite()))
        {
            let p = out.positions[v];
            return Err(at_part(format!(
                "vertex {v} of the build is at ({}, {}, {}) mm after the transforms and the unit: not a finite point",
                p[0], p[1], p[2]
            )));
        }
        Ok(out)
    }

    /// Triangles the build items make, saturating; each object counted once (its total
    /// over its components), the component graph walked without recursion. A path of
    /// components deeper than [`MAX_COMPONENT_DEPTH`] (a cycle, or absurd nesting) and a
    /// reference to a missing object are errors.
    fn count_triangles(&self) -> Result<u64, String> {
        let mut total_of: BTreeMap<&str, u64> = BTreeMap::new();
        let mut sum = 0u64;
        for (root, _) in &self.items {
            // (object, index of the next component to visit) on the current path.
            let mut path: Vec<(&str, usize)> = vec![(root.as_str(), 0)];
            while let Some(&mut (id, ref mut next)) = path.last_mut() {
                let obj = self.objects.get(id).ok_or_else(|| missing(id))?;
                if total_of.contains_key(id) {
                    path.pop();
                    continue;
                }
                if let Some((cid, _)) = obj.components.get(*next) {
                    *next += 1;
                    if !total_of.contains_key(cid.as_str()) {
                        if path.len() > MAX_COMPONENT_DEPTH {
                            return Err(format!(
                                "components nest deeper than {MAX_COMPONENT_DEPTH} levels at object {} (a reference cycle?)",
                                shown(cid.as_bytes())
                            ));
                        }
                        path.push((cid.as_str(), 0));
                    }
                    continue;
                }
                let mut t = obj.mesh.triangles.len() as u64;
                for (cid, _) in &obj.components {
                    let c = total_of.get(cid.as_str()).copied().unwrap_or(0);
                    t = t.saturating_add(c);
                }
                total_of.insert(id, t);
                path.pop();
            }
            sum = sum.saturating_add(total_of.get(root.as_str()).copied().unwrap_or(0));
        }
        Ok(sum)
    }
}

fn missing(id: &str) -> String {
    format!(
        "a build item or component refers to object {}, which does not exist",
        shown(id.as_bytes())
    )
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

/// 3MF core: one mesh object in millimetres, built once. Its vertices are the binary
/// STL's: each coordinate rounded to f32 (`Mesh::round_to_f32`, which welds by exact
/// position — the core spec forbids duplicate vertices in a mesh), written in the shortest
/// decimal form that reads back as that same f64. So a reader in f64 (fglc's) gets the
/// STL's vertices bit for bit, and one in f32 gets the STL's f32 (the decimal is within
/// half an f64 step of an f32 value, which is therefore the nearest f32 to it).
pub(crate) fn write_3mf(mesh: &Mesh, out: &mut dyn Write) -> std::io::Result<()> {
    use std::fmt::Write as _;
    let mut welded = crate::mesh::weld::weld(mesh);
    welded.round_to_f32();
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
