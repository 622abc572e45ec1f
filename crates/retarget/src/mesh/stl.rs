//! STL, binary and ASCII. Written here rather than taken from `stl_io` because CAD exporters
//! (SolidWorks among them) begin binary files' 80-byte header with `solid`, which `stl_io`
//! 0.11 then reads as ASCII and fails on; here a file whose size is exactly what its
//! triangle count says is binary whatever its header, which is how Assimp and MeshLab tell.

use super::MeshData;
use std::collections::HashMap;

/// Header (80 bytes) and triangle count (u32, little-endian).
const HEADER: usize = 84;
/// Per triangle: normal and three vertices (12 f32) and a 2-byte attribute.
const TRIANGLE: usize = 50;

pub fn parse(bytes: &[u8]) -> Result<MeshData, String> {
    let starts_solid = {
        let head = &bytes[..bytes.len().min(512)];
        let text = String::from_utf8_lossy(head);
        text.trim_start_matches('\u{feff}')
            .trim_start()
            .to_ascii_lowercase()
            .starts_with("solid")
    };
    if bytes.len() >= HEADER {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        let need = HEADER as u64 + count * TRIANGLE as u64;
        let len = bytes.len() as u64;
        // An exact fit is binary even when the header says "solid"; a file that does not
        // start with "solid" is binary, and may carry trailing bytes some exporters pad.
        if need == len || (!starts_solid && need <= len) {
            return binary(bytes, count as usize);
        }
        let mismatch = format!(
            "binary STL declares {count} triangles ({need} bytes with the header), but the file has {len} bytes"
        );
        if !starts_solid {
            return Err(mismatch);
        }
        // "solid" and the wrong size: ASCII, or a binary file cut short whose header says
        // "solid" (then the size is the problem to report, not the encoding).
        if std::str::from_utf8(bytes).is_err() {
            return Err(format!(
                "{mismatch} (its header says \"solid\", but it is not text)"
            ));
        }
    } else if !starts_solid {
        return Err(format!(
            "{} bytes: too short for a binary STL (an 84-byte header) and not an ASCII STL (no \"solid\")",
            bytes.len()
        ));
    }
    ascii(bytes)
}

/// Vertices shared by index: STL repeats every corner in each triangle that uses it.
#[derive(Default)]
struct Welder {
    mesh: MeshData,
    index: HashMap<[u64; 3], u32>,
}

impl Welder {
    fn vertex(&mut self, v: [f64; 3]) -> Result<u32, String> {
        if v.iter().any(|c| !c.is_finite()) {
            return Err(format!("vertex {v:?} is not finite"));
        }
        // +0.0 and -0.0 are the same corner.
        let key = v.map(|c| (c + 0.0).to_bits());
        if let Some(&i) = self.index.get(&key) {
            return Ok(i);
        }
        let i = u32::try_from(self.mesh.vertices.len())
            .map_err(|_| "more than 2^32 vertices".to_string())?;
        self.mesh.vertices.push(v);
        self.index.insert(key, i);
        Ok(i)
    }
}

fn binary(bytes: &[u8], count: usize) -> Result<MeshData, String> {
    if count == 0 {
        return Err("binary STL with 0 triangles".into());
    }
    let mut w = Welder::default();
    // `count` triangles fit in the file (checked by the caller), so this is bounded by it.
    w.mesh.triangles.reserve(count);
    let f = |at: usize| {
        f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as f64
    };
    for t in 0..count {
        let base = HEADER + t * TRIANGLE + 12;
        let mut tri = [0u32; 3];
        for (k, slot) in tri.iter_mut().enumerate() {
            let at = base + 12 * k;
            *slot = w
                .vertex([f(at), f(at + 4), f(at + 8)])
                .map_err(|e| format!("triangle {t}: {e}"))?;
        }
        w.mesh.triangles.push(tri);
    }
    Ok(w.mesh)
}

fn ascii(bytes: &[u8]) -> Result<MeshData, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        format!(
            "starts with \"solid\" but is not text (invalid UTF-8 at byte {}), nor a binary STL whose size matches its triangle count",
            e.valid_up_to()
        )
    })?;
    let mut w = Welder::default();
    let mut corners: Vec<u32> = Vec::with_capacity(3);
    let mut ended = false;
    for (n, line) in text.lines().enumerate() {
        let mut tok = line.split_whitespace();
        match tok.next().map(|t| t.to_ascii_lowercase()).as_deref() {
            Some("vertex") => {
                let mut v = [0.0; 3];
                for c in &mut v {
                    let t = tok.next().ok_or_else(|| {
                        format!("line {}: a vertex needs three coordinates", n + 1)
                    })?;
                    *c = t
                        .parse::<f64>()
                        .map_err(|_| format!("line {}: {t:?} is not a number", n + 1))?;
                }
                corners.push(w.vertex(v).map_err(|e| format!("line {}: {e}", n + 1))?);
            }
            Some("endloop") => {
                // Facets are triangles; a loop of more corners (which no exporter writes,
                // but the grammar allows) becomes a fan.
                if corners.len() < 3 {
                    return Err(format!(
                        "line {}: a facet with {} vertices (3 needed)",
                        n + 1,
                        corners.len()
                    ));
                }
                for k in 1..corners.len() - 1 {
                    w.mesh
                        .triangles
                        .push([corners[0], corners[k], corners[k + 1]]);
                }
                corners.clear();
            }
            Some("endsolid") => ended = true,
            _ => {}
        }
    }
    if !corners.is_empty() {
        return Err("ASCII STL ends inside a facet (a vertex after the last endloop)".into());
    }
    if w.mesh.triangles.is_empty() {
        return Err(if ended {
            "ASCII STL with no facets".into()
        } else {
            "starts with \"solid\" but has no facets and no \"endsolid\": not an ASCII STL, and not a binary one (its size does not match its triangle count)".into()
        });
    }
    Ok(w.mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary_stl(header: &[u8], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend((tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend([0u8; 12]);
            for v in t {
                for c in v {
                    b.extend(c.to_le_bytes());
                }
            }
            b.extend([0u8; 2]);
        }
        b
    }

    const TWO: [[[f32; 3]; 3]; 2] = [
        [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
    ];

    #[test]
    fn a_binary_file_whose_header_says_solid_is_read_as_binary() {
        let m = parse(&binary_stl(b"solid SolidWorks part", &TWO)).unwrap();
        assert_eq!(m.triangles.len(), 2);
        // Shared corners are welded: 4 distinct points.
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles[1], [1, 3, 2]);
    }

    #[test]
    fn a_count_beyond_the_file_is_refused_before_reading() {
        let mut b = binary_stl(b"part", &TWO);
        b[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = parse(&b).unwrap_err();
        assert!(e.contains("declares 4294967295 triangles"), "{e}");
        let cut = binary_stl(b"solid part", &TWO);
        let e = parse(&cut[..cut.len() - 7]).unwrap_err();
        assert!(
            e.starts_with("binary STL declares 2 triangles (184 bytes"),
            "{e}"
        );
        assert!(parse(b"tiny").unwrap_err().contains("too short"));
    }

    #[test]
    fn ascii_reads_facets_and_names_the_bad_line() {
        let good = "solid t\nfacet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\nendsolid t\n";
        let m = parse(good.as_bytes()).unwrap();
        assert_eq!(
            m.vertices,
            vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        );
        let bad = good.replace("vertex 1 0 0", "vertex 1 zero 0");
        assert_eq!(
            parse(bad.as_bytes()).unwrap_err(),
            "line 5: \"zero\" is not a number"
        );
        let nan = good.replace("vertex 1 0 0", "vertex 1 NaN 0");
        assert!(parse(nan.as_bytes()).unwrap_err().contains("not finite"));
    }
}
