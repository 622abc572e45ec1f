//! Wavefront OBJ through `tobj`: positions and faces (triangulated as fans), every object
//! and group in the file; materials (`mtllib`) are not needed and not read.

use super::MeshData;

pub fn parse(bytes: &[u8]) -> Result<MeshData, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let text = positions_and_faces(bytes)?;
    let mut reader = std::io::BufReader::new(text.as_bytes());
    // A material library would be another file to find; the geometry is all we use.
    let (models, _materials) =
        tobj::load_obj_buf(&mut reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| format!("not a valid OBJ: {e}"))?;
    let mut mesh = MeshData::default();
    for m in &models {
        let p = &m.mesh.positions;
        if p.len() % 3 != 0 {
            return Err(format!(
                "object {:?}: {} coordinates, not whole vertices",
                m.name,
                p.len()
            ));
        }
        let base = mesh.vertices.len();
        let base32 = u32::try_from(base).map_err(|_| "more than 2^32 vertices".to_string())?;
        mesh.vertices.extend(
            p.chunks_exact(3)
                .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]),
        );
        let n = (mesh.vertices.len() - base) as u32;
        for t in m.mesh.indices.chunks(3) {
            let [a, b, c] = t else {
                return Err(format!(
                    "object {:?}: a face with {} corners",
                    m.name,
                    t.len()
                ));
            };
            // tobj checks face indices against the file's vertices; this checks them
            // against the object's own, which is what the offset assumes.
            if [a, b, c].iter().any(|&&i| i >= n) {
                return Err(format!(
                    "object {:?}: a face indexes a missing vertex",
                    m.name
                ));
            }
            mesh.triangles.push([a + base32, b + base32, c + base32]);
        }
    }
    if mesh.vertices.is_empty() {
        return Err(
            "not a valid OBJ: no faces over its vertices (\"f\" lines indexing \"v x y z\" lines)"
                .into(),
        );
    }
    Ok(mesh)
}

/// The lines tobj is given: vertices, faces with their texture and normal indices dropped
/// (only positions are used), objects and groups; every face index checked against the
/// vertices before it. tobj turns a relative index past the start (`f 1/-4/1` with two
/// `vt`) into a huge one and multiplies it unchecked (`vt * 2 + 1`), which overflows in a
/// checked build and wraps in release (the AFL++ mesh_obj target: 12 crash inputs, all
/// that).
fn positions_and_faces(bytes: &[u8]) -> Result<String, String> {
    let text = String::from_utf8_lossy(bytes);
    let mut out = String::with_capacity(text.len());
    let mut vertices: i64 = 0;
    for (n, line) in text.lines().enumerate() {
        let mut tokens = line.split_whitespace();
        match tokens.next() {
            Some("v") => {
                vertices += 1;
                out.push_str(line);
            }
            Some("f") => {
                out.push('f');
                for corner in tokens {
                    let index = corner.split('/').next().unwrap_or("");
                    let i: i64 = index.parse().map_err(|_| {
                        format!(
                            "not a valid OBJ: line {}: face corner {corner:?} has no vertex index",
                            n + 1
                        )
                    })?;
                    if i == 0 || i.unsigned_abs() > vertices as u64 {
                        return Err(format!(
                            "not a valid OBJ: line {}: face index {i}, with {vertices} vertices before it",
                            n + 1
                        ));
                    }
                    out.push(' ');
                    out.push_str(index);
                }
            }
            Some("o" | "g") => out.push_str(line),
            _ => continue,
        }
        out.push('\n');
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_becomes_two_triangles_and_a_bad_index_is_named() {
        let m = parse(b"o q\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let e = parse(b"v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap_err();
        assert!(e.contains("face index 9, with 2 vertices"), "{e}");
        assert!(parse(b"\x00\x01garbage").unwrap_err().contains("no faces"));
    }

    #[test]
    fn relative_indices_past_the_start_are_refused_not_overflowed() {
        // From the AFL++ mesh_obj crashes: a relative texture index past the first `vt`.
        let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nf 1/1 2/-4 3/1\n";
        let mesh = parse(obj.as_bytes()).unwrap();
        assert_eq!(mesh.triangles.len(), 1, "texture indices are not used");
        let e = parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9\n").unwrap_err();
        assert!(e.contains("line 4") && e.contains("-9"), "{e}");
        let e = parse(b"v 0 0 0\nf 1 2 99999999999999999999\n").unwrap_err();
        assert!(e.contains("line 2"), "{e}");
        let e = parse(b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap_err();
        assert!(e.contains("0 vertices before it"), "{e}");
        // Relative indices within range are fine.
        let mesh = parse(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n").unwrap();
        assert_eq!(mesh.triangles, vec![[0, 1, 2]]);
    }
}
