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
    let mut reader = std::io::BufReader::new(bytes);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quad_becomes_two_triangles_and_a_bad_index_is_named() {
        let m = parse(b"o q\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        assert_eq!(m.vertices.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let e = parse(b"v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap_err();
        assert!(e.contains("out of bounds"), "{e}");
        assert!(parse(b"\x00\x01garbage").unwrap_err().contains("no faces"));
    }
}
