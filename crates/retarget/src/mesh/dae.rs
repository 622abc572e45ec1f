//! COLLADA 1.4/1.5 `.dae`: the triangles of every `<geometry>` the visual scene instances,
//! each placed by its node's transforms (`matrix`, `translate`, `rotate`, `scale`, in
//! document order, outermost node first), in metres by `<asset><unit meter>` and turned
//! Z-up by `<up_axis>` as Gazebo reads it (COLLADA's default is Y_UP). Without a visual
//! scene every geometry is taken as it is. Materials, normals and texture coordinates are
//! not needed and not read.

use super::{MeshData, MAX_VERTICES};
use nalgebra::{Matrix4, Point3, Rotation3, Unit, Vector3};
use roxmltree::{Document, Node};
use std::collections::HashMap;

/// How deep nodes (and `instance_node` references, which could form a cycle) may nest.
const MAX_DEPTH: usize = 64;
/// How many nodes may be visited in all: instancing can repeat a subtree exponentially
/// with depth, which the depth limit alone does not bound.
const MAX_VISITS: usize = 1 << 20;

pub fn parse(bytes: &[u8]) -> Result<MeshData, String> {
    let text = std::str::from_utf8(bytes)
        .map_err(|e| format!("not text (invalid UTF-8 at byte {})", e.valid_up_to()))?;
    // roxmltree refuses DTDs by default, so no entity expansion can blow up.
    let doc = Document::parse(text).map_err(|e| format!("not valid XML: {e}"))?;
    let root = doc.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Err(format!(
            "not COLLADA: the root element is <{}>",
            root.tag_name().name()
        ));
    }
    let ids: HashMap<&str, Node> = doc
        .descendants()
        .filter_map(|n| n.attribute("id").map(|id| (id, n)))
        .collect();
    let asset = child(root, "asset");
    let meter = match asset
        .and_then(|a| child(a, "unit"))
        .and_then(|u| u.attribute("meter"))
    {
        Some(m) => match m.trim().parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => v,
            _ => return Err(format!("<unit meter={m:?}> is not a positive number")),
        },
        None => 1.0,
    };
    let up = asset
        .and_then(|a| child(a, "up_axis"))
        .and_then(|u| u.text())
        .map(str::trim)
        .unwrap_or("Y_UP");
    let to_z_up = match up {
        "Z_UP" => Matrix4::identity(),
        // y becomes z: +90° about x.
        "Y_UP" => Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
            .to_homogeneous(),
        // x becomes z: -90° about y.
        "X_UP" => Rotation3::from_axis_angle(&Vector3::y_axis(), -std::f64::consts::FRAC_PI_2)
            .to_homogeneous(),
        other => return Err(format!("<up_axis> {other:?} is not X_UP, Y_UP or Z_UP")),
    };
    let top = Matrix4::new_scaling(meter) * to_z_up;

    let mut out = Scene {
        ids: &ids,
        cache: HashMap::new(),
        mesh: MeshData::default(),
        visits: 0,
    };
    let scene = child(root, "scene")
        .and_then(|s| child(s, "instance_visual_scene"))
        .and_then(|i| i.attribute("url"))
        .map(|url| {
            target(&ids, url, "visual_scene")
                .ok_or_else(|| format!("<instance_visual_scene url={url:?}>: no such visual_scene"))
        })
        .transpose()?
        .or_else(|| doc.descendants().find(|n| n.has_tag_name("visual_scene")));
    match scene {
        Some(vs) => {
            for n in vs.children().filter(|n| n.has_tag_name("node")) {
                out.node(n, &top, 0)?;
            }
        }
        None => {
            for g in doc.descendants().filter(|n| n.has_tag_name("geometry")) {
                out.instance(g, &top)?;
            }
        }
    }
    if out.mesh.triangles.is_empty() {
        return Err("no triangles: the scene instances no <geometry> with a <mesh> of triangles, polylist or polygons".into());
    }
    Ok(out.mesh)
}

fn child<'a, 'i>(n: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(name))
}

/// The element a `#id` URL names, if it is a `<kind>`.
fn target<'a, 'i>(
    ids: &HashMap<&str, Node<'a, 'i>>,
    url: &str,
    kind: &str,
) -> Option<Node<'a, 'i>> {
    let n = *ids.get(url.strip_prefix('#')?)?;
    n.has_tag_name(kind).then_some(n)
}

fn numbers<T: std::str::FromStr>(n: Node, what: &str) -> Result<Vec<T>, String> {
    n.text()
        .unwrap_or("")
        .split_whitespace()
        .map(|t| {
            t.parse::<T>()
                .map_err(|_| format!("{what}: {t:?} is not a number"))
        })
        .collect()
}

fn usize_attr(n: Node, name: &str, what: &str) -> Result<Option<usize>, String> {
    n.attribute(name)
        .map(|v| {
            v.trim()
                .parse::<usize>()
                .map_err(|_| format!("{what}: {name}={v:?} is not a count"))
        })
        .transpose()
}

struct Scene<'d, 'a, 'i> {
    ids: &'d HashMap<&'i str, Node<'a, 'i>>,
    /// Each geometry's own triangles, parsed once however often it is instanced.
    cache: HashMap<String, MeshData>,
    mesh: MeshData,
    visits: usize,
}

impl<'d, 'a, 'i> Scene<'d, 'a, 'i> {
    fn node(&mut self, n: Node<'a, 'i>, parent: &Matrix4<f64>, depth: usize) -> Result<(), String> {
        let name = n.attribute("id").or(n.attribute("name")).unwrap_or("?");
        if depth > MAX_DEPTH {
            return Err(format!(
                "node {name:?}: nodes nest more than {MAX_DEPTH} deep (an instance_node cycle?)"
            ));
        }
        self.visits += 1;
        if self.visits > MAX_VISITS {
            return Err(format!(
                "the scene visits more than {MAX_VISITS} nodes (instance_node repeats)"
            ));
        }
        let mut m = *parent;
        for c in n.children().filter(|c| c.is_element()) {
            let what = format!("node {name:?}: <{}>", c.tag_name().name());
            let local = match c.tag_name().name() {
                "matrix" => {
                    let v: Vec<f64> = numbers(c, &what)?;
                    let [a, b, cc, d, e, f, g, h, i, j, k, l, mm, nn, o, p] = v[..] else {
                        return Err(format!("{what}: {} numbers, 16 needed", v.len()));
                    };
                    // Row-major, as Matrix4::new takes its arguments.
                    Matrix4::new(a, b, cc, d, e, f, g, h, i, j, k, l, mm, nn, o, p)
                }
                "translate" => {
                    let v: Vec<f64> = numbers(c, &what)?;
                    let [x, y, z] = v[..] else {
                        return Err(format!("{what}: {} numbers, 3 needed", v.len()));
                    };
                    Matrix4::new_translation(&Vector3::new(x, y, z))
                }
                "rotate" => {
                    let v: Vec<f64> = numbers(c, &what)?;
                    let [x, y, z, deg] = v[..] else {
                        return Err(format!("{what}: {} numbers, 4 needed", v.len()));
                    };
                    let axis = Vector3::new(x, y, z);
                    if axis.norm() == 0.0 || !axis.norm().is_finite() {
                        return Err(format!("{what}: zero or invalid axis"));
                    }
                    Rotation3::from_axis_angle(&Unit::new_normalize(axis), deg.to_radians())
                        .to_homogeneous()
                }
                "scale" => {
                    let v: Vec<f64> = numbers(c, &what)?;
                    let [x, y, z] = v[..] else {
                        return Err(format!("{what}: {} numbers, 3 needed", v.len()));
                    };
                    Matrix4::new_nonuniform_scaling(&Vector3::new(x, y, z))
                }
                "lookat" | "skew" => {
                    return Err(format!(
                        "{what} is not supported (matrix, translate, rotate, scale)"
                    ))
                }
                _ => continue,
            };
            m *= local;
        }
        for c in n.children().filter(|c| c.is_element()) {
            match c.tag_name().name() {
                "node" => self.node(c, &m, depth + 1)?,
                "instance_node" => {
                    let url = c.attribute("url").unwrap_or("");
                    let t = target(self.ids, url, "node").ok_or_else(|| {
                        format!("node {name:?}: <instance_node url={url:?}>: no such node")
                    })?;
                    self.node(t, &m, depth + 1)?;
                }
                "instance_geometry" => {
                    let url = c.attribute("url").unwrap_or("");
                    let g = target(self.ids, url, "geometry").ok_or_else(|| {
                        format!("node {name:?}: <instance_geometry url={url:?}>: no such geometry")
                    })?;
                    self.instance(g, &m)?;
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Adds geometry `g`'s triangles placed by `m`.
    fn instance(&mut self, g: Node<'a, 'i>, m: &Matrix4<f64>) -> Result<(), String> {
        let id = g.attribute("id").unwrap_or("").to_string();
        if !self.cache.contains_key(&id) {
            let local = geometry(g, self.ids)?;
            self.cache.insert(id.clone(), local);
        }
        let local = &self.cache[&id];
        if self.mesh.vertices.len() + local.vertices.len() > MAX_VERTICES {
            return Err(format!(
                "the scene instances more than {MAX_VERTICES} vertices, more than a robot part may have"
            ));
        }
        let base = self.mesh.vertices.len() as u32;
        for v in &local.vertices {
            let p = m.transform_point(&Point3::from(*v));
            self.mesh.vertices.push([p.x, p.y, p.z]);
        }
        self.mesh
            .triangles
            .extend(local.triangles.iter().map(|t| t.map(|i| i + base)));
        Ok(())
    }
}

/// One `<geometry>`'s positions and triangles (every primitive of its `<mesh>`).
fn geometry(g: Node, ids: &HashMap<&str, Node>) -> Result<MeshData, String> {
    let gname = g.attribute("id").or(g.attribute("name")).unwrap_or("?");
    let what = format!("geometry {gname:?}");
    let Some(mesh) = child(g, "mesh") else {
        // convex_mesh, spline, brep: nothing with triangles.
        return Ok(MeshData::default());
    };
    // Positions: each primitive's VERTEX input names a <vertices> whose POSITION input
    // names a <source> (some exporters point VERTEX at the source directly).
    let positions = |url: &str| -> Result<Vec<[f64; 3]>, String> {
        let mut n = *ids
            .get(url.strip_prefix('#').unwrap_or(url))
            .ok_or_else(|| format!("{what}: input source {url:?}: no such element"))?;
        if n.has_tag_name("vertices") {
            let pos = n
                .children()
                .find(|c| c.has_tag_name("input") && c.attribute("semantic") == Some("POSITION"))
                .and_then(|c| c.attribute("source"))
                .ok_or_else(|| format!("{what}: <vertices> without a POSITION input"))?;
            n = *ids
                .get(pos.strip_prefix('#').unwrap_or(pos))
                .ok_or_else(|| format!("{what}: POSITION source {pos:?}: no such element"))?;
        }
        source_points(n, &what)
    };
    let mut out = MeshData::default();
    let mut cache: HashMap<String, (u32, usize)> = HashMap::new();
    for prim in mesh.children().filter(|c| c.is_element()) {
        let kind = prim.tag_name().name();
        if !matches!(
            kind,
            "triangles" | "polylist" | "polygons" | "trifans" | "tristrips"
        ) {
            continue;
        }
        let pw = format!("{what}: <{kind}>");
        let inputs: Vec<Node> = prim
            .children()
            .filter(|c| c.has_tag_name("input"))
            .collect();
        let mut stride = 1;
        let mut vertex = None;
        for i in &inputs {
            let off = usize_attr(*i, "offset", &pw)?.unwrap_or(0);
            stride = stride.max(
                off.checked_add(1)
                    .ok_or_else(|| format!("{pw}: offset too large"))?,
            );
            if i.attribute("semantic") == Some("VERTEX") {
                vertex = Some((off, i.attribute("source").unwrap_or("")));
            }
        }
        let Some((voff, src)) = vertex else {
            return Err(format!("{pw}: no VERTEX input"));
        };
        if !cache.contains_key(src) {
            let pts = positions(src)?;
            let base =
                u32::try_from(out.vertices.len()).map_err(|_| "too many vertices".to_string())?;
            cache.insert(src.to_string(), (base, pts.len()));
            out.vertices.extend(pts);
            if out.vertices.len() > MAX_VERTICES {
                return Err(format!("{what}: more than {MAX_VERTICES} vertices"));
            }
        }
        let (base, count) = cache[src];
        // Polygons as corner lists (vertex indices), each checked against the positions.
        let mut polys: Vec<Vec<u32>> = Vec::new();
        let corners_of = |p: &[usize], n_corners: usize, at: usize| -> Result<Vec<u32>, String> {
            (0..n_corners)
                .map(|k| {
                    let idx = at + k * stride + voff;
                    let v = *p.get(idx).ok_or_else(|| {
                        format!(
                            "{pw}: <p> has {} indices, fewer than its counts need",
                            p.len()
                        )
                    })?;
                    if v >= count {
                        return Err(format!("{pw}: index {v}, but the positions hold {count}"));
                    }
                    Ok(base + v as u32)
                })
                .collect()
        };
        match kind {
            "triangles" => {
                let p: Vec<usize> = match child(prim, "p") {
                    Some(p) => numbers(p, &pw)?,
                    None => Vec::new(),
                };
                let n = usize_attr(prim, "count", &pw)?.unwrap_or(p.len() / (3 * stride));
                // Checked against the indices there are before anything is built from it.
                if n.checked_mul(3 * stride).is_none_or(|need| need > p.len()) {
                    return Err(format!(
                        "{pw}: count {n} needs {} indices, <p> has {}",
                        n.saturating_mul(3 * stride),
                        p.len()
                    ));
                }
                for t in 0..n {
                    polys.push(corners_of(&p, 3, t * 3 * stride)?);
                }
            }
            "polylist" => {
                let p: Vec<usize> = match child(prim, "p") {
                    Some(p) => numbers(p, &pw)?,
                    None => Vec::new(),
                };
                let vcount: Vec<usize> = match child(prim, "vcount") {
                    Some(v) => numbers(v, &pw)?,
                    None => return Err(format!("{pw}: no <vcount>")),
                };
                let mut at = 0usize;
                for &k in &vcount {
                    let need = k.checked_mul(stride).and_then(|s| s.checked_add(at));
                    if need.is_none_or(|need| need > p.len()) {
                        return Err(format!(
                            "{pw}: <vcount> needs more than the {} indices <p> has",
                            p.len()
                        ));
                    }
                    polys.push(corners_of(&p, k, at)?);
                    at += k * stride;
                }
            }
            _ => {
                // polygons, trifans, tristrips: one <p> per polygon, fan or strip.
                for pn in prim.children().filter(|c| c.has_tag_name("p")) {
                    let p: Vec<usize> = numbers(pn, &pw)?;
                    let corners = corners_of(&p, p.len() / stride, 0)?;
                    if kind == "tristrips" {
                        for k in 2..corners.len() {
                            let (a, b) = if k % 2 == 0 {
                                (k - 2, k - 1)
                            } else {
                                (k - 1, k - 2)
                            };
                            polys.push(vec![corners[a], corners[b], corners[k]]);
                        }
                    } else {
                        polys.push(corners);
                    }
                }
            }
        }
        for c in polys {
            for k in 1..c.len().saturating_sub(1) {
                out.triangles.push([c[0], c[k], c[k + 1]]);
            }
        }
    }
    Ok(out)
}

/// A `<source>`'s points: the first three parameters of each element of its accessor.
fn source_points(s: Node, what: &str) -> Result<Vec<[f64; 3]>, String> {
    let sid = s.attribute("id").unwrap_or("?");
    let sw = format!("{what}: source {sid:?}");
    if !s.has_tag_name("source") {
        return Err(format!("{sw}: not a <source>"));
    }
    let arr = child(s, "float_array").ok_or_else(|| format!("{sw}: no <float_array>"))?;
    let values: Vec<f64> = numbers(arr, &sw)?;
    if let Some(c) = usize_attr(arr, "count", &sw)? {
        if c != values.len() {
            return Err(format!(
                "{sw}: <float_array count=\"{c}\"> holds {} numbers",
                values.len()
            ));
        }
    }
    let acc = child(s, "technique_common").and_then(|t| child(t, "accessor"));
    let (count, stride, offset) = match acc {
        Some(a) => (
            usize_attr(a, "count", &sw)?.unwrap_or(values.len() / 3),
            usize_attr(a, "stride", &sw)?.unwrap_or(3),
            usize_attr(a, "offset", &sw)?.unwrap_or(0),
        ),
        None => (values.len() / 3, 3, 0),
    };
    if stride < 3 {
        return Err(format!("{sw}: accessor stride {stride}, positions need 3"));
    }
    let need = count
        .checked_mul(stride)
        .and_then(|n| n.checked_add(offset));
    if need.is_none_or(|n| n > values.len()) {
        return Err(format!(
            "{sw}: accessor count {count} × stride {stride} (offset {offset}) reads past the {} numbers of its array",
            values.len()
        ));
    }
    Ok((0..count)
        .map(|i| {
            let at = offset + i * stride;
            [values[at], values[at + 1], values[at + 2]]
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit right triangle in millimetres, Z-up, placed by a node 10 mm along x.
    const TRI: &str = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="pos"><float_array id="pa" count="9">0 0 0 1 0 0 0 1 0</float_array>
      <technique_common><accessor source="#pa" count="3" stride="3"/></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <triangles count="1"><input semantic="VERTEX" source="#v" offset="0"/><p>0 1 2</p></triangles>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><translate>10 0 0</translate>
    <instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>"##;

    #[test]
    fn units_and_node_transforms_are_applied() {
        let m = parse(TRI.as_bytes()).unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        let want = [[0.010, 0.0, 0.0], [0.011, 0.0, 0.0], [0.010, 0.001, 0.0]];
        for (v, w) in m.vertices.iter().zip(want) {
            for k in 0..3 {
                assert!((v[k] - w[k]).abs() < 1e-12, "{v:?} vs {w:?}");
            }
        }
        // Y-up: the file's y is the URDF's z.
        let y_up = parse(TRI.replace("Z_UP", "Y_UP").as_bytes()).unwrap();
        assert!(
            (y_up.vertices[2][2] - 0.001).abs() < 1e-12,
            "{:?}",
            y_up.vertices
        );
    }

    #[test]
    fn counts_past_the_data_are_named() {
        let e = parse(
            TRI.replace(r#"count="3" stride"#, r#"count="300" stride"#)
                .as_bytes(),
        )
        .unwrap_err();
        assert!(e.contains("accessor count 300"), "{e}");
        let e = parse(TRI.replace("<p>0 1 2</p>", "<p>0 1 7</p>").as_bytes()).unwrap_err();
        assert!(e.contains("index 7, but the positions hold 3"), "{e}");
        let e = parse(
            TRI.replace(r#"triangles count="1""#, r#"triangles count="99999999999""#)
                .as_bytes(),
        )
        .unwrap_err();
        assert!(e.contains("count 99999999999 needs"), "{e}");
        let cyc = TRI.replace(
            r##"<instance_geometry url="#g"/>"##,
            r##"<instance_node url="#n"/>"##,
        );
        assert!(parse(cyc.as_bytes())
            .unwrap_err()
            .contains("nest more than"));
    }
}
