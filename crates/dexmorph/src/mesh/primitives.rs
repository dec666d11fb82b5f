//! Closed, outward-oriented triangle meshes of simple solids, for tests, benchmarks and demos.

use crate::geometry::Vec3;
use crate::mesh::MeshBuffer;

/// The box `[min, max]`: 8 vertices, 12 triangles.
pub fn cuboid(min: Vec3, max: Vec3) -> MeshBuffer {
    let vertices = (0..8)
        .map(|c| {
            [
                if c & 1 == 0 { min[0] } else { max[0] },
                if c & 2 == 0 { min[1] } else { max[1] },
                if c & 4 == 0 { min[2] } else { max[2] },
            ]
        })
        .collect();
    let quads =
        [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    MeshBuffer { vertices, triangles }
}

/// A sphere of `radius` around `centre`: a subdivided icosahedron, with `20 * 4^level`
/// triangles whose vertices lie on the sphere (the solid is inscribed in the ball).
pub fn icosphere(centre: Vec3, radius: f64, level: u32) -> MeshBuffer {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let mut vertices: Vec<Vec3> = vec![
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let mut triangles: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(triangles.len() * 4);
        let mut midpoint = |a: u32, b: u32, vertices: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let (p, q) = (vertices[a as usize], vertices[b as usize]);
                vertices.push([0, 1, 2].map(|k| 0.5 * (p[k] + q[k])));
                (vertices.len() - 1) as u32
            })
        };
        for &[a, b, c] in &triangles {
            let ab = midpoint(a, b, &mut vertices);
            let bc = midpoint(b, c, &mut vertices);
            let ca = midpoint(c, a, &mut vertices);
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    let vertices = vertices
        .into_iter()
        .map(|p| {
            let n = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            [0, 1, 2].map(|k| centre[k] + radius * p[k] / n)
        })
        .collect();
    MeshBuffer { vertices, triangles }
}

/// A torus around the z axis through `centre`: tube of radius `minor` around a circle of
/// radius `major`, with `segments` quads around the circle and `sides` around the tube.
pub fn torus(centre: Vec3, major: f64, minor: f64, segments: u32, sides: u32) -> MeshBuffer {
    let tau = std::f64::consts::TAU;
    let mut vertices = Vec::with_capacity((segments * sides) as usize);
    for s in 0..segments {
        let a = tau * f64::from(s) / f64::from(segments);
        for k in 0..sides {
            let b = tau * f64::from(k) / f64::from(sides);
            let r = major + minor * b.cos();
            vertices.push([
                centre[0] + r * a.cos(),
                centre[1] + r * a.sin(),
                centre[2] + minor * b.sin(),
            ]);
        }
    }
    let id = |s: u32, k: u32| (s % segments) * sides + (k % sides);
    let mut triangles = Vec::with_capacity((2 * segments * sides) as usize);
    for s in 0..segments {
        for k in 0..sides {
            let (a, b, c, d) = (id(s, k), id(s + 1, k), id(s + 1, k + 1), id(s, k + 1));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    MeshBuffer { vertices, triangles }
}

/// Concatenates buffers into one (shells overlap or nest as they were given).
pub fn merge(parts: &[MeshBuffer]) -> MeshBuffer {
    let mut out = MeshBuffer::default();
    for p in parts {
        let base = out.vertices.len() as u32;
        out.vertices.extend_from_slice(&p.vertices);
        out.triangles.extend(p.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    out
}
