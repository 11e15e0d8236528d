//! PLY (Stanford polygon format): ASCII, binary little-endian and binary big-endian bodies.
//! The `vertex` element's `x`, `y`, `z` (any scalar type) and the `face` element's
//! `vertex_indices` (or `vertex_index`) list are read; every other element and property is
//! skipped by its declared type. Polygons are fan-triangulated.

use super::text::{as_str, tokens, TokenStream};
use super::{finite, push_fan, push_vertex, reserve, shown, Location, MeshError};
use crate::mesh::Mesh;
use std::io::Write;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &[u8]) -> Option<Scalar> {
        Some(match name {
            b"char" | b"int8" => Scalar::I8,
            b"uchar" | b"uint8" => Scalar::U8,
            b"short" | b"int16" => Scalar::I16,
            b"ushort" | b"uint16" => Scalar::U16,
            b"int" | b"int32" => Scalar::I32,
            b"uint" | b"uint32" => Scalar::U32,
            b"float" | b"float32" => Scalar::F32,
            b"double" | b"float64" => Scalar::F64,
            _ => return None,
        })
    }
    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: Vec<u8>,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    value: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: Vec<u8>,
    count: usize,
    props: Vec<Property>,
}

#[derive(Clone, Copy, PartialEq)]
enum Body {
    Ascii,
    Binary { little: bool },
}

pub(crate) fn read_ply(bytes: &[u8]) -> Result<Mesh, MeshError> {
    let (elements, body, body_start, header_lines) = read_header(bytes)?;
    let mut mesh = Mesh::new();
    let mut src: Box<dyn Source> = match body {
        Body::Ascii => Box::new(AsciiSource::new(&bytes[body_start..], header_lines)),
        Body::Binary { little } => Box::new(BinarySource {
            bytes,
            pos: body_start,
            little,
        }),
    };
    let mut face = Vec::new();
    for el in &elements {
        let is_vertex = el.name == b"vertex";
        let is_face = el.name == b"face";
        let axis = |p: &Property| match p.name.as_slice() {
            b"x" => Some(0),
            b"y" => Some(1),
            b"z" => Some(2),
            _ => None,
        };
        if is_vertex {
            for k in 0..3 {
                if !el
                    .props
                    .iter()
                    .any(|p| p.list.is_none() && axis(p) == Some(k))
                {
                    return Err(MeshError::new(format!(
                        "the PLY vertex element has no `{}` property",
                        ["x", "y", "z"][k]
                    )));
                }
            }
            reserve(&mut mesh, el.count.min(bytes.len() / 3), 0)?;
        }
        // An element without properties takes no bytes: its count, however large, reads
        // nothing (and every other element consumes at least a byte or a token an item,
        // so the loop below ends with the input).
        if el.props.is_empty() {
            continue;
        }
        for item in 0..el.count {
            let mut p = [0.0; 3];
            for prop in &el.props {
                match prop.list {
                    None => {
                        let (x, at) = src.scalar(prop.value)?;
                        if is_vertex {
                            if let Some(k) = axis(prop) {
                                p[k] = finite(x, &format!("coordinate of vertex {item}"), at)?;
                            }
                        }
                    }
                    Some(count_type) => {
                        let (n, at) = src.scalar(count_type)?;
                        let n = integer(n, "list length", at)?;
                        let indices = is_face
                            && (prop.name == b"vertex_indices" || prop.name == b"vertex_index");
                        face.clear();
                        for _ in 0..n {
                            let (i, at) = src.scalar(prop.value)?;
                            if indices {
                                let i = integer(i, "vertex index", at)?;
                                if i >= mesh.positions.len() {
                                    return Err(MeshError {
                                        message: format!(
                                            "face {item} uses vertex {i}, but the file has {} vertices",
                                            mesh.positions.len()
                                        ),
                                        at: Some(at),
                                    });
                                }
                                face.push(i as u32);
                            }
                        }
                        if indices {
                            if face.len() < 3 {
                                return Err(MeshError {
                                    message: format!(
                                        "face {item} has {} vertices; a face needs at least 3",
                                        face.len()
                                    ),
                                    at: Some(at),
                                });
                            }
                            push_fan(&mut mesh, &face)?;
                        }
                    }
                }
            }
            if is_vertex {
                push_vertex(&mut mesh, p)?;
            }
        }
    }
    Ok(mesh)
}

fn integer(x: f64, what: &str, at: Location) -> Result<usize, MeshError> {
    if x >= 0.0 && x.fract() == 0.0 && x < u32::MAX as f64 {
        Ok(x as usize)
    } else {
        Err(MeshError {
            message: format!("{what} {x} is not a valid non-negative integer"),
            at: Some(at),
        })
    }
}

type Header = (Vec<Element>, Body, usize, usize);

fn read_header(bytes: &[u8]) -> Result<Header, MeshError> {
    let mut elements: Vec<Element> = Vec::new();
    let mut body = None;
    let mut offset = 0;
    for (line, raw) in bytes.split_inclusive(|&b| b == b'\n').enumerate() {
        let line = line + 1;
        offset += raw.len();
        let text = raw.strip_suffix(b"\n").unwrap_or(raw);
        let text = text.strip_suffix(b"\r").unwrap_or(text);
        let mut tok = tokens(text);
        let first = tok.next();
        if line == 1 {
            if first != Some(b"ply") {
                return Err(MeshError::at_line("a PLY file must start with `ply`", 1));
            }
            continue;
        }
        match first {
            Some(b"format") => {
                body = Some(match tok.next() {
                    Some(b"ascii") => Body::Ascii,
                    Some(b"binary_little_endian") => Body::Binary { little: true },
                    Some(b"binary_big_endian") => Body::Binary { little: false },
                    other => {
                        return Err(MeshError::at_line(
                            format!("unknown PLY format `{}`", shown(other.unwrap_or(b""))),
                            line,
                        ))
                    }
                })
            }
            Some(b"element") => {
                let name = tok.next().unwrap_or(b"").to_vec();
                let count = super::text::count(tok.next(), "element count", line)?;
                elements.push(Element {
                    name,
                    count,
                    props: Vec::new(),
                });
            }
            Some(b"property") => {
                let Some(el) = elements.last_mut() else {
                    return Err(MeshError::at_line("`property` before any `element`", line));
                };
                let bad = |t: Option<&[u8]>| {
                    MeshError::at_line(
                        format!("unknown PLY type `{}`", shown(t.unwrap_or(b""))),
                        line,
                    )
                };
                let t = tok.next();
                let prop = if t == Some(b"list") {
                    let c = tok.next();
                    let count = Scalar::parse(c.unwrap_or(b"")).ok_or_else(|| bad(c))?;
                    let v = tok.next();
                    let value = Scalar::parse(v.unwrap_or(b"")).ok_or_else(|| bad(v))?;
                    Property {
                        name: tok.next().unwrap_or(b"").to_vec(),
                        list: Some(count),
                        value,
                    }
                } else {
                    let value = Scalar::parse(t.unwrap_or(b"")).ok_or_else(|| bad(t))?;
                    Property {
                        name: tok.next().unwrap_or(b"").to_vec(),
                        list: None,
                        value,
                    }
                };
                el.props.push(prop);
            }
            Some(b"end_header") => {
                let body = body.ok_or_else(|| {
                    MeshError::at_line("the PLY header has no `format` line", line)
                })?;
                return Ok((elements, body, offset, line));
            }
            Some(b"comment") | Some(b"obj_info") | None => {}
            Some(other) => {
                return Err(MeshError::at_line(
                    format!("unexpected `{}` in the PLY header", shown(other)),
                    line,
                ))
            }
        }
    }
    Err(MeshError::at_byte(
        "the PLY header has no `end_header`",
        bytes.len() as u64,
    ))
}

/// A PLY body: yields scalar values with the place they came from.
trait Source {
    fn scalar(&mut self, ty: Scalar) -> Result<(f64, Location), MeshError>;
}

struct BinarySource<'a> {
    bytes: &'a [u8],
    pos: usize,
    little: bool,
}

impl Source for BinarySource<'_> {
    fn scalar(&mut self, ty: Scalar) -> Result<(f64, Location), MeshError> {
        let at = Location::Byte(self.pos as u64);
        let n = ty.size();
        let Some(b) = self.bytes.get(self.pos..self.pos + n) else {
            return Err(MeshError::at_byte(
                format!(
                    "the binary PLY body is truncated: the file ends at {} bytes",
                    self.bytes.len()
                ),
                self.bytes.len() as u64,
            ));
        };
        let mut a = [0u8; 8];
        a[..n].copy_from_slice(b);
        if !self.little {
            a[..n].reverse();
        }
        self.pos += n;
        let x = match ty {
            Scalar::I8 => a[0] as i8 as f64,
            Scalar::U8 => a[0] as f64,
            Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
            Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
            Scalar::F64 => f64::from_le_bytes(a),
        };
        Ok((x, at))
    }
}

struct AsciiSource<'a> {
    toks: TokenStream<'a>,
}

impl<'a> AsciiSource<'a> {
    fn new(body: &'a [u8], header_lines: usize) -> Self {
        AsciiSource {
            toks: TokenStream::new(body, None, header_lines),
        }
    }
}

impl Source for AsciiSource<'_> {
    fn scalar(&mut self, ty: Scalar) -> Result<(f64, Location), MeshError> {
        let Some((line, t)) = self.toks.next_token() else {
            return Err(MeshError::at_line(
                "the PLY body ends before all declared elements are read",
                self.toks.last_line(),
            ));
        };
        let x: f64 = as_str(t)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| MeshError::at_line(format!("`{}` is not a number", shown(t)), line))?;
        if !matches!(ty, Scalar::F32 | Scalar::F64) && x.fract() != 0.0 {
            return Err(MeshError::at_line(
                format!("`{}` should be an integer", shown(t)),
                line,
            ));
        }
        Ok((x, Location::Line(line)))
    }
}

/// Binary little-endian PLY with double coordinates (exact round trip) and `uint` indices.
pub(crate) fn write_ply_binary(mesh: &Mesh, out: &mut dyn Write) -> std::io::Result<()> {
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment fglc\nelement vertex {}\n\
         property double x\nproperty double y\nproperty double z\nelement face {}\n\
         property list uchar uint vertex_indices\nend_header\n",
        mesh.positions.len(),
        mesh.triangles.len()
    )?;
    let mut buf = Vec::with_capacity(24 * 1024);
    for p in &mesh.positions {
        for x in p {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        if buf.len() >= 24 * 1000 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    for t in &mesh.triangles {
        buf.push(3);
        for i in t {
            buf.extend_from_slice(&i.to_le_bytes());
        }
        if buf.len() >= 24 * 1000 {
            out.write_all(&buf)?;
            buf.clear();
        }
    }
    out.write_all(&buf)
}
