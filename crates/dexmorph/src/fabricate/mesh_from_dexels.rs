//! A closed, oriented, 2-manifold triangle mesh of a dexel grid's solid, by marching cubes on
//! the grid's own lattice.
//!
//! **Lattice.** Lattice points sit on the rays, at the ray centres across and at the centres
//! of the depth cells along them: point `(i, j, m)` is ray `(i, j)` at depth `(m + 1/2) delta`
//! (depths from the frame's origin plane; [`Frame::covering`] anchors that plane on a
//! multiple of `delta`, so for axis frames this is the cubic lattice of cell centres). A point
//! is inside when a closed interval of its ray contains it. A ring of empty rays around the
//! frame and empty levels beyond the intervals close the surface at the frame's edges.
//!
//! **Vertices** lie on the lattice edges whose two points differ, strictly inside the edge (a
//! fraction [`EDGE_MARGIN`] of the step away from both points, so no triangle degenerates):
//! - along a ray, at the interval endpoint itself (the one belonging to the interval that
//!   contains the edge's inside point), so the mesh passes through the grid's endpoints and
//!   re-dexelizing it in the same frame gives them back;
//! - across the rays, between an inside ray `A` and an outside ray `B` at level `z`: where the
//!   linear interpolation of the surface's height between the two rays reaches `z`. If `B`'s
//!   interval below `z` overlaps `A`'s interval `[a, b]` in depth, the upper surface runs from
//!   `b` on `A` to that interval's top `g0` on `B`, reaching `z` at `(b - z) / (b - g0)`; if
//!   `B`'s interval above overlaps, the lower surface runs from `a` to its bottom `g1`,
//!   reaching `z` at `(z - a) / (g1 - a)`; the nearer of the two wins. On planes, the
//!   interpolation is exact. With neither, the edge crosses a wall parallel to the rays,
//!   whose position the grid knows only to a cell: the vertex goes where the level's
//!   membership averaged over the 3 x 3 rays around `A` and around `B` falls to one half
//!   (halfway, on the dexel volume's cell boundary, for a wall along the lattice; nearer the
//!   true wall for oblique walls, which halves the error of the halfway choice on a cylinder),
//!   within [`WALL_RANGE`] of the edge's middle, and only where that average is above one
//!   half at `A` and below at `B` (in a feature or a slot one ray thin it says nothing about
//!   the wall, which stays halfway).
//!
//! **Faces** come from the case table of the `cube_polygons` module, which proves the result
//! closed, oriented and 2-manifold for any consistent face decisions. An ambiguous face
//! across the rays (inside points diagonally opposite at one level) separates them: the
//! dexel volume's columns touch there only along a line. An ambiguous face along the rays has
//! one interval ending (depth `b`) on one ray and one starting (depth `a'`) on the other
//! within the step; the two columns' boxes overlap, and the face connects the inside points,
//! exactly when `a' < b`. Both cubes sharing the face see the same two depths.
//!
//! **Thin features.** An interval that contains no lattice point (shorter than a step, or
//! between two levels) has no vertex and is left out; a gap between intervals that contains
//! no lattice point is closed. Both are counted, with their volumes, in [`DexelMesh`].
//! Across the rays, a feature one ray wide keeps its rays, but as marching cubes does: a
//! column alone at a level becomes a diamond of half a cell's area, and columns touching
//! only at a corner stay apart (a wall one ray thick running diagonally loses up to half its
//! volume; on a tube whose wall is 1.2 steps thick, the mesh has 5% less volume than the
//! dexel volume).
//!
//! **Cost.** Runs of lattice levels per ray, then the vertices of the edges between
//! neighbouring rays, then the cubes, each pass in parallel over rows of rays. Only cubes with
//! differing corners are visited, found by merging the level runs of their four rays, so
//! time and memory follow the surface (and the number of rays), never the enclosed volume.

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::fabricate::cube_polygons::{connect_bit, cube_case, is_ambiguous, EDGE_CORNERS};
use crate::geometry::Vec3;
use crate::grid::dexel_grid::{DexelGrid, RAY_ROOM};
use crate::grid::frame::Frame;
use crate::mesh::MeshBuffer;
use crate::progress::Progress;
use crate::sample::memory_estimate::{try_reserve, try_reserve_exact};

/// How far from the middle of its edge (in lattice steps) a vertex on a wall parallel to the
/// rays may be placed, so that it stays at least a quarter step from both rays.
pub const WALL_RANGE: f64 = 0.25;

/// How far (in lattice steps) every vertex stays from both ends of its lattice edge.
pub const EDGE_MARGIN: f64 = 1.0 / 1024.0;

/// The mesh of a grid and what the lattice could not represent.
#[derive(Debug, Clone, PartialEq)]
pub struct DexelMesh {
    /// Closed, consistently outward-oriented, 2-manifold triangles; empty when no interval
    /// contains a lattice point.
    pub mesh: MeshBuffer,
    /// Intervals that contain no lattice point, left out of the mesh.
    pub lost_intervals: u64,
    /// Their dexel volume (length times `delta^2`).
    pub lost_volume: f64,
    /// Gaps between intervals that contain no lattice point, closed in the mesh.
    pub filled_gaps: u64,
    /// Their dexel volume.
    pub filled_volume: f64,
    /// Lattice cubes with differing corners, each holding part of the surface. The mesh and
    /// the dexel volume (less the lost intervals, plus the closed gaps) agree outside these
    /// cubes, so their volumes differ by at most `surface_cubes * delta^3`.
    pub surface_cubes: u64,
}

/// The progress phase of [`mesh_from_dexels`].
pub const PHASE: &str = "mesh";

/// A run of lattice levels `k0..=k1` inside one interval (or several, merged across gaps that
/// hold no level) of a ray, from depth `a` to depth `b`.
#[derive(Debug, Clone, Copy)]
struct Run {
    k0: i32,
    k1: i32,
    a: f32,
    b: f32,
}

/// The level runs of every ray (CSR), with what was left out.
struct Runs {
    offsets: Vec<u32>,
    runs: Vec<Run>,
    lost: u64,
    lost_length: f64,
    filled: u64,
    filled_length: f64,
}

/// Marks a vertex index as a cube centroid, local to its band of rows, until renumbered.
const CENTROID: u32 = 1 << 31;

/// The meshing of `grid`; see the module documentation.
///
/// Fails with [`Error::ResourceLimit`] when the mesh would need `2^31` vertices or more, or
/// the depths span more than `2^30` lattice steps; with [`Error::OutOfMemory`] when its
/// buffers, reserved fallibly, cannot grow; with [`Error::Cancelled`] when `progress` is
/// cancelled.
pub fn mesh_from_dexels(grid: &DexelGrid, progress: &Progress) -> Result<DexelMesh> {
    let frame = *grid.frame();
    let delta = frame.delta();
    let [lo, hi] = grid.domain();
    let limit = f64::from(1u32 << 30);
    if f64::from(lo).abs() / delta > limit || f64::from(hi).abs() / delta > limit {
        return Err(Error::ResourceLimit(format!(
            "depths {lo}..{hi} span more than 2^30 lattice steps of {delta}"
        )));
    }
    let (nu, nw) = (frame.nu(), frame.nw());
    progress.start(PHASE, 3 * (nw as u64 + 1));
    let runs = level_runs(grid, progress)?;
    let lattice = Lattice { frame, nu, nw, delta, runs: &runs };

    let vertical = 2 * runs.runs.len();
    let mut vertices: Vec<Vec3> = Vec::new();
    try_reserve_exact(&mut vertices, 2 * vertical, "the mesh's vertices on the rays")?;
    for j in 0..nw {
        for i in 0..nu {
            for run in lattice.ray(i as isize, j as isize) {
                vertices.push(lattice.vertical_vertex(i, j, run.k0 - 1, run.a));
                vertices.push(lattice.vertical_vertex(i, j, run.k1, run.b));
            }
        }
    }
    let (x_base, y_base) = lattice.pair_vertices(&mut vertices, progress)?;

    const ROWS: usize = 4;
    type Band = (Vec<[u32; 3]>, Vec<Vec3>, u64);
    let bands: Vec<Band> = (0..(nw + 1).div_ceil(ROWS))
        .into_par_iter()
        .map(|band| {
            progress.check()?;
            let mut triangles = Vec::new();
            let mut centroids = Vec::new();
            let mut cubes = 0;
            let rows = band * ROWS..((band + 1) * ROWS).min(nw + 1);
            for row in rows.clone() {
                for col in 0..=nu {
                    try_reserve(&mut triangles, RAY_ROOM, "a band's triangles")?;
                    try_reserve(&mut centroids, RAY_ROOM, "a band's vertices")?;
                    let column = lattice.cube_column(col as isize - 1, row as isize - 1);
                    cubes += column.emit(
                        &lattice,
                        &x_base,
                        &y_base,
                        &vertices,
                        &mut triangles,
                        &mut centroids,
                    );
                }
            }
            progress.advance(PHASE, rows.len() as u64)?;
            Ok((triangles, centroids, cubes))
        })
        .collect::<Result<_>>()?;
    let mut triangles = Vec::new();
    let (count, centres) = bands.iter().fold((0, 0), |(t, c), b| (t + b.0.len(), c + b.1.len()));
    try_reserve_exact(&mut triangles, count, "the mesh's triangles")?;
    try_reserve_exact(&mut vertices, centres, "the mesh's vertices")?;
    let mut surface_cubes = 0;
    for (mut tris, centroids, cubes) in bands {
        surface_cubes += cubes;
        let base = vertices.len() as u32;
        if u32::try_from(vertices.len() + centroids.len()).is_err() {
            return Err(Error::ResourceLimit("more than 2^32 mesh vertices".into()));
        }
        for t in &mut tris {
            for v in t.iter_mut() {
                if *v & CENTROID != 0 {
                    *v = base + (*v & !CENTROID);
                }
            }
        }
        vertices.extend(centroids);
        triangles.append(&mut tris);
    }
    Ok(DexelMesh {
        mesh: MeshBuffer { vertices, triangles },
        lost_intervals: runs.lost,
        lost_volume: runs.lost_length * delta * delta,
        filled_gaps: runs.filled,
        filled_volume: runs.filled_length * delta * delta,
        surface_cubes,
    })
}

/// Pass 1: the level runs of every ray, in parallel chunks of rays.
fn level_runs(grid: &DexelGrid, progress: &Progress) -> Result<Runs> {
    const CHUNK: usize = 4096;
    let delta = grid.frame().delta();
    let rays = grid.rays();
    type Chunk = (Vec<u32>, Vec<Run>, u64, f64, u64, f64);
    let chunks: Vec<Chunk> = (0..rays.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            progress.check()?;
            let mut counts = Vec::new();
            try_reserve_exact(&mut counts, CHUNK, "a chunk of rays' counts")?;
            let mut out: Vec<Run> = Vec::new();
            let (mut lost, mut lost_length, mut filled, mut filled_length) = (0, 0.0, 0, 0.0);
            for r in c * CHUNK..((c + 1) * CHUNK).min(rays) {
                try_reserve(&mut out, grid.ray(r).len() / 2, "the level runs of a chunk of rays")?;
                let start = out.len();
                for p in grid.ray(r).chunks_exact(2) {
                    let (a, b) = (p[0], p[1]);
                    let k0 = (f64::from(a) / delta - 0.5).ceil() as i32;
                    let k1 = (f64::from(b) / delta - 0.5).floor() as i32;
                    if k0 > k1 {
                        lost += 1;
                        lost_length += f64::from(b - a);
                        continue;
                    }
                    let same_ray = out.len() > start;
                    match out.last_mut() {
                        Some(last) if same_ray && k0 <= last.k1 + 1 => {
                            filled += 1;
                            filled_length += f64::from(a - last.b);
                            last.k1 = k1;
                            last.b = b;
                        }
                        _ => out.push(Run { k0, k1, a, b }),
                    }
                }
                counts.push((out.len() - start) as u32);
            }
            Ok((counts, out, lost, lost_length, filled, filled_length))
        })
        .collect::<Result<_>>()?;
    let mut all = Runs {
        offsets: Vec::new(),
        runs: Vec::new(),
        lost: 0,
        lost_length: 0.0,
        filled: 0,
        filled_length: 0.0,
    };
    try_reserve_exact(&mut all.offsets, rays + 1, "the level runs' offsets")?;
    let total = chunks.iter().map(|c| c.1.len()).sum();
    try_reserve_exact(&mut all.runs, total, "the level runs")?;
    all.offsets.push(0);
    for (counts, runs, lost, lost_length, filled, filled_length) in chunks {
        let mut at = all.runs.len() as u32;
        for n in counts {
            at += n;
            all.offsets.push(at);
        }
        all.runs.extend(runs);
        all.lost += lost;
        all.lost_length += lost_length;
        all.filled += filled;
        all.filled_length += filled_length;
    }
    progress.advance(PHASE, grid.frame().nw() as u64 + 1)?;
    Ok(all)
}

/// The lattice of a grid: its frame and the level runs of its rays.
struct Lattice<'a> {
    frame: Frame,
    nu: usize,
    nw: usize,
    delta: f64,
    runs: &'a Runs,
}

impl Lattice<'_> {
    /// The runs of ray `(i, j)`; none off the frame.
    fn ray(&self, i: isize, j: isize) -> &[Run] {
        if i < 0 || j < 0 || i >= self.nu as isize || j >= self.nw as isize {
            return &[];
        }
        let r = j as usize * self.nu + i as usize;
        &self.runs.runs[self.runs.offsets[r] as usize..self.runs.offsets[r + 1] as usize]
    }

    /// The index of the first run of ray `(i, j)` in the global run order.
    fn first_run(&self, i: isize, j: isize) -> u32 {
        if i < 0 || j < 0 || i >= self.nu as isize || j >= self.nw as isize {
            return 0;
        }
        self.runs.offsets[j as usize * self.nu + i as usize]
    }

    /// Depth of level `m`.
    fn level(&self, m: i32) -> f64 {
        (f64::from(m) + 0.5) * self.delta
    }

    /// The point at lattice coordinates `(x, y)` (in rays) and depth `t`.
    fn world(&self, x: f64, y: f64, t: f64) -> Vec3 {
        let f = &self.frame;
        let (a, b) = ((x + 0.5) * self.delta, (y + 0.5) * self.delta);
        let (o, u, w, v) = (f.origin(), f.u(), f.w(), f.direction());
        [0, 1, 2].map(|k| o[k] + a * u[k] + b * w[k] + t * v[k])
    }

    /// The vertex on ray `(i, j)` between levels `m` and `m + 1`, at depth `d` kept inside.
    fn vertical_vertex(&self, i: usize, j: usize, m: i32, d: f32) -> Vec3 {
        let (lo, hi) = (self.level(m), self.level(m + 1));
        let margin = EDGE_MARGIN * self.delta;
        let t = f64::from(d).clamp(lo + margin, hi - margin);
        self.world(i as f64, j as f64, t)
    }

    /// Pass 2: the vertices on the edges between neighbouring rays, appended to `vertices`
    /// pair after pair (pairs along `u`, row by row, then pairs along `w`), each pair's in
    /// increasing level; returns the first vertex index of every pair along `u` and `w`,
    /// with one entry more.
    fn pair_vertices(
        &self,
        vertices: &mut Vec<Vec3>,
        progress: &Progress,
    ) -> Result<(Vec<u32>, Vec<u32>)> {
        let (nu, nw) = (self.nu as isize, self.nw as isize);
        // Rows of pairs: along u for j in 0..nw (i in -1..nu), then along w for j in -1..nw
        // (i in 0..nu).
        let rows: Vec<(bool, isize)> =
            (0..nw).map(|j| (true, j)).chain((-1..nw).map(|j| (false, j))).collect();
        let done: Vec<(Vec<u32>, Vec<Vec3>)> = rows
            .par_iter()
            .map(|&(along_u, j)| {
                progress.check()?;
                let mut counts = Vec::new();
                try_reserve_exact(&mut counts, self.nu + 1, "a row's vertex counts")?;
                let mut out = Vec::new();
                if along_u {
                    for i in -1..nu {
                        let before = out.len();
                        self.pair(i, j, i + 1, j, &mut out);
                        counts.push((out.len() - before) as u32);
                    }
                } else {
                    for i in 0..nu {
                        let before = out.len();
                        self.pair(i, j, i, j + 1, &mut out);
                        counts.push((out.len() - before) as u32);
                    }
                }
                Ok((counts, out))
            })
            .collect::<Result<_>>()?;
        progress.advance(PHASE, self.nw as u64 + 1)?;
        let (mut x_base, mut y_base) = (Vec::new(), Vec::new());
        try_reserve_exact(&mut x_base, (self.nu + 1) * self.nw + 1, "the mesh's vertex index")?;
        try_reserve_exact(&mut y_base, self.nu * (self.nw + 1) + 1, "the mesh's vertex index")?;
        let pairs = done.iter().map(|d| d.1.len()).sum();
        try_reserve_exact(vertices, pairs, "the mesh's vertices between rays")?;
        let mut at = vertices.len();
        for (k, (counts, out)) in done.into_iter().enumerate() {
            let base = if k < self.nw { &mut x_base } else { &mut y_base };
            for n in counts {
                base.push(at as u32);
                at += n as usize;
            }
            vertices.extend(out);
            if vertices.len() >= CENTROID as usize {
                return Err(Error::ResourceLimit(format!(
                    "a mesh of {} vertices or more exceeds the 2^31 this mesher can index",
                    vertices.len()
                )));
            }
        }
        x_base.push(at as u32);
        y_base.push(at as u32);
        Ok((x_base, y_base))
    }

    /// Whether lattice point `(i, j, m)` is inside (off the frame: outside).
    fn inside(&self, i: isize, j: isize, m: i32) -> bool {
        let runs = self.ray(i, j);
        let k = runs.partition_point(|r| r.k1 < m);
        runs.get(k).is_some_and(|r| r.k0 <= m)
    }

    /// Where a wall parallel to the rays crosses level `m` between the inside ray `a` and
    /// the outside ray `b`, as a fraction from `a` to `b`: where the level's membership,
    /// averaged over the 3 x 3 rays around each, falls to one half between the two (the
    /// cell boundary for a wall along the lattice, nearer the true wall when it runs
    /// obliquely), kept within [`WALL_RANGE`] of the edge's middle; halfway unless the
    /// average is above one half at `a` and below at `b`.
    fn wall(&self, ai: isize, aj: isize, bi: isize, bj: isize, m: i32) -> f64 {
        let filtered = |i: isize, j: isize| {
            let n: u32 = (-1..=1)
                .flat_map(|di| (-1..=1).map(move |dj| (di, dj)))
                .map(|(di, dj)| u32::from(self.inside(i + di, j + dj, m)))
                .sum();
            f64::from(n) / 9.0
        };
        let (fa, fb) = (filtered(ai, aj), filtered(bi, bj));
        // Only between bulk and empty space: in a feature one ray thin (or a slot one ray
        // wide) the average says nothing about the wall, which stays on the cell boundary.
        let t = if fa > 0.5 && fb < 0.5 { (fa - 0.5) / (fa - fb) } else { 0.5 };
        t.clamp(0.5 - WALL_RANGE, 0.5 + WALL_RANGE)
    }

    /// Appends the vertices on the edges between rays `p` and `q` (neighbours along `u` or
    /// `w`), in increasing level.
    fn pair(&self, pi: isize, pj: isize, qi: isize, qj: isize, out: &mut Vec<Vec3>) {
        let (p, q) = (self.ray(pi, pj), self.ray(qi, qj));
        let (mut cp, mut cq) = (Cursor::new(p), Cursor::new(q));
        let Some(mut m) = [p.first(), q.first()].into_iter().flatten().map(|r| r.k0).min() else {
            return;
        };
        loop {
            cp.seek(m);
            cq.seek(m);
            let (sp, sq) = (cp.contains(m), cq.contains(m));
            let next = cp.change(m).min(cq.change(m));
            if sp != sq {
                for level in m..next {
                    let (a, b) = if sp { (&cp, &cq) } else { (&cq, &cp) };
                    let ta = crossing(a.run(), b, self.level(level)).unwrap_or_else(|| {
                        let (ai, aj, bi, bj) = if sp { (pi, pj, qi, qj) } else { (qi, qj, pi, pj) };
                        self.wall(ai, aj, bi, bj, level)
                    });
                    let t = if sp { ta } else { 1.0 - ta };
                    let (x, y) =
                        (pi as f64 + t * (qi - pi) as f64, pj as f64 + t * (qj - pj) as f64);
                    out.push(self.world(x, y, self.level(level)));
                }
            }
            if next == i32::MAX {
                return;
            }
            m = next;
        }
    }
}

/// A walk up the runs of one ray, level by level in increasing order.
struct Cursor<'a> {
    runs: &'a [Run],
    /// The first run that ends at or above the last level sought.
    at: usize,
}

impl<'a> Cursor<'a> {
    fn new(runs: &'a [Run]) -> Self {
        Cursor { runs, at: 0 }
    }

    /// Moves to level `m` (never backwards).
    fn seek(&mut self, m: i32) {
        while self.runs.get(self.at).is_some_and(|r| r.k1 < m) {
            self.at += 1;
        }
    }

    /// Whether level `m` (at or after the level sought, before the next run) is inside.
    fn contains(&self, m: i32) -> bool {
        self.runs.get(self.at).is_some_and(|r| r.k0 <= m && m <= r.k1)
    }

    /// The first level after `m` (the level sought) where membership changes; `i32::MAX`
    /// when it never does.
    fn change(&self, m: i32) -> i32 {
        match self.runs.get(self.at) {
            Some(r) if r.k0 <= m => r.k1 + 1,
            Some(r) => r.k0,
            None => i32::MAX,
        }
    }

    /// The run at the cursor: the one containing the level sought, or the next one above.
    fn run(&self) -> Run {
        self.runs[self.at]
    }
}

/// Where the surface crosses depth `z` between a ray whose run `a` contains it and a ray
/// (`b`, sought to `z`'s level) that is outside there, as a fraction of the way from the
/// first ray to the second (see the module documentation), kept inside the edge.
fn crossing(a: Run, b: &Cursor<'_>, z: f64) -> Option<f64> {
    let (lo, hi) = (f64::from(a.a), f64::from(a.b));
    let mut t = f64::INFINITY;
    if let Some(below) = b.at.checked_sub(1).map(|k| b.runs[k]) {
        let g0 = f64::from(below.b);
        if g0 > lo {
            t = t.min((hi - z) / (hi - g0));
        }
    }
    if let Some(above) = b.runs.get(b.at) {
        let g1 = f64::from(above.a);
        if g1 < hi {
            t = t.min((z - lo) / (g1 - lo));
        }
    }
    t.is_finite().then(|| t.clamp(EDGE_MARGIN, 1.0 - EDGE_MARGIN))
}

/// The four rays around a column of cubes: index `bx + 2 by` is ray `(i + bx, j + by)`.
struct CubeColumn<'a> {
    i: isize,
    j: isize,
    lines: [&'a [Run]; 4],
    first: [u32; 4],
}

/// The rays at the ends of the four edges across the rays of a cube, in the order of the
/// pairs: along `u` at `by = 0` and `1`, along `w` at `bx = 0` and `1`.
const PAIR_LINES: [(usize, usize); 4] = [(0, 1), (2, 3), (0, 2), (1, 3)];

/// The rays of the four faces along the rays, in the order of [`connect_bit`]: `u = 0`,
/// `u = 1`, `w = 0`, `w = 1`.
const FACE_LINES: [(usize, usize); 4] = [(0, 2), (1, 3), (0, 1), (2, 3)];

impl Lattice<'_> {
    /// The column of cubes whose lowest corner ray is `(i, j)`.
    fn cube_column(&self, i: isize, j: isize) -> CubeColumn<'_> {
        let at = |k: usize| (i + (k & 1) as isize, j + (k >> 1) as isize);
        CubeColumn {
            i,
            j,
            lines: std::array::from_fn(|k| self.ray(at(k).0, at(k).1)),
            first: std::array::from_fn(|k| self.first_run(at(k).0, at(k).1)),
        }
    }
}

impl CubeColumn<'_> {
    /// Appends the triangles of every cube of the column with differing corners; returns how
    /// many cubes that was.
    fn emit(
        &self,
        lattice: &Lattice<'_>,
        x_base: &[u32],
        y_base: &[u32],
        vertices: &[Vec3],
        triangles: &mut Vec<[u32; 3]>,
        centroids: &mut Vec<Vec3>,
    ) -> u64 {
        let Some(first) = self.lines.iter().filter_map(|l| l.first()).map(|r| r.k0).min() else {
            return 0;
        };
        let mut cubes = 0;
        let (nu, nw) = (lattice.nu as isize, lattice.nw as isize);
        let (i, j) = (self.i, self.j);
        let along_u = |by: isize| {
            (0..nw).contains(&(j + by)).then(|| x_base[((j + by) * (nu + 1) + i + 1) as usize])
        };
        let along_w = |bx: isize| {
            (0..nu).contains(&(i + bx)).then(|| y_base[((j + 1) * nu + i + bx) as usize])
        };
        // The first vertex of each pair (unused for pairs off the frame, which hold none).
        let bases = [along_u(0), along_u(1), along_w(0), along_w(1)].map(|b| b.unwrap_or(0));
        let mut cursors = self.lines.map(Cursor::new);
        let mut walk = Walk { rank: [0; 4], previous: None };
        let mut m = first - 1;
        loop {
            cursors.iter_mut().for_each(|c| c.seek(m));
            let state = (0..4).fold(0u8, |s, l| s | u8::from(cursors[l].contains(m)) << l);
            let next = cursors.iter().map(|c| c.change(m)).min().unwrap_or(i32::MAX);
            if next == i32::MAX {
                return cubes;
            }
            let mixed = state != 0 && state != 15;
            for k in if mixed { m } else { next - 1 }..next {
                cursors.iter_mut().for_each(|c| c.seek(k));
                let cube = Cube { column: self, cursors: &cursors, k, bases };
                cube.emit(&mut walk, vertices, triangles, centroids);
                cubes += 1;
            }
            m = next;
        }
    }
}

/// What the walk up a column carries from cube to cube: per pair, how many of its vertices
/// lie below the current cube's lower level, and the lower corners of the previous cube.
struct Walk {
    rank: [u32; 4],
    previous: Option<u8>,
}

/// Whether the two rays of pair `p` differ in the corner bits `state`.
fn differs(state: u8, p: usize) -> u32 {
    let (a, b) = PAIR_LINES[p];
    u32::from((state >> a & 1) != (state >> b & 1))
}

/// One cube: between levels `k` and `k + 1` of a column, its cursors sought to `k`.
struct Cube<'a, 'b> {
    column: &'a CubeColumn<'a>,
    cursors: &'b [Cursor<'a>; 4],
    k: i32,
    bases: [u32; 4],
}

impl Cube<'_, '_> {
    fn emit(
        &self,
        walk: &mut Walk,
        vertices: &[Vec3],
        triangles: &mut Vec<[u32; 3]>,
        centroids: &mut Vec<Vec3>,
    ) {
        let k = self.k;
        // The levels between the previous cube and this one hold no pair vertex: they are
        // either consecutive, or the levels in between have all four rays alike.
        if let Some(previous) = walk.previous {
            (0..4).for_each(|p| walk.rank[p] += differs(previous, p));
        }
        let c = self.cursors;
        let lower = (0..4).fold(0u8, |s, l| s | u8::from(c[l].contains(k)) << l);
        let upper = (0..4).fold(0u8, |s, l| s | u8::from(c[l].contains(k + 1)) << l);
        walk.previous = Some(lower);
        let mut index = usize::from(lower) | usize::from(upper) << 4;
        for (f, &(p, q)) in FACE_LINES.iter().enumerate() {
            if is_ambiguous(index, f) {
                // One ray's run ends within the step (its top), the other's starts.
                let (top, bottom) = if lower >> p & 1 == 1 { (p, q) } else { (q, p) };
                if c[bottom].run().a < c[top].run().b {
                    index |= connect_bit(f);
                }
            }
        }
        let case = cube_case(index);
        let slot = |s: u8| -> u32 {
            let s = s as usize;
            if s >= 8 {
                let l = s - 8;
                let run = self.column.first[l] + c[l].at as u32;
                2 * run + u32::from(lower >> l & 1 == 1)
            } else {
                let p = if s < 4 { s & 1 } else { 2 + (s & 1) };
                let upper_level = (s & 3) >> 1 == 1;
                let above = if upper_level { differs(lower, p) } else { 0 };
                self.bases[p] + walk.rank[p] + above
            }
        };
        let first_centroid = centroids.len() as u32;
        for cycle in &case.centroids {
            let mut sum = [0.0; 3];
            for &e in cycle {
                let v = vertices[slot(e) as usize];
                (0..3).for_each(|d| sum[d] += v[d]);
            }
            centroids.push(sum.map(|x| x / cycle.len() as f64));
        }
        for t in &case.triangles {
            triangles.push(t.map(|s| {
                if s >= 12 {
                    CENTROID | (first_centroid + u32::from(s - 12))
                } else {
                    slot(s)
                }
            }));
        }
        debug_assert!(case.triangles.iter().flatten().all(|&s| s >= 12 || {
            let (a, b) = EDGE_CORNERS[s as usize];
            (index >> a & 1) != (index >> b & 1)
        }));
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::geometry::{cross, dot, norm, sub, Aabb};
    use crate::grid::frame::Axis;
    use crate::grid::stats::GridStats;
    use crate::mesh::mesh_topology::checks::assert_closed_manifold;
    use crate::mesh::primitives::{cuboid, icosphere, merge, torus};
    use crate::mesh::Mesh;
    use crate::sample::dexelize_mesh::{dexelize, DexelizeOptions};

    fn grid_of(buffer: MeshBuffer, direction: Vec3, delta: f64) -> DexelGrid {
        let mesh = Mesh::new(buffer).unwrap();
        let frame = Frame::covering(&mesh.bbox(), direction, delta, delta).unwrap();
        dexelize(&mesh, &frame, &DexelizeOptions::default(), &Progress::new()).unwrap().grid
    }

    /// The mesh's volume against the grid's, within the bound of [`DexelMesh`]; returns the
    /// relative difference.
    fn check_volume(grid: &DexelGrid, dm: &DexelMesh) -> f64 {
        let volume = assert_closed_manifold(&dm.mesh);
        let dexel = GridStats::of(grid).volume - dm.lost_volume + dm.filled_volume;
        let d = grid.frame().delta();
        let bound = dm.surface_cubes as f64 * d * d * d;
        assert!((volume - dexel).abs() <= bound, "{volume} vs {dexel} (bound {bound})");
        (volume - dexel).abs() / dexel
    }

    #[test]
    fn analytic_solids_mesh_closed_and_manifold_with_their_volume() {
        let solids = [
            ("box", cuboid([0.13, -0.21, 0.05], [0.92, 0.47, 0.61]), 0.05),
            ("sphere", icosphere([0.1, 0.2, -0.3], 1.0, 4), 0.05),
            ("torus", torus([0.0, 0.0, 0.0], 1.0, 0.35, 64, 32), 0.04),
        ];
        for (name, buffer, delta) in solids {
            for direction in [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.3, -0.5, 0.81]] {
                let grid = grid_of(buffer.clone(), direction, delta);
                let dm = mesh_from_dexels(&grid, &Progress::new()).unwrap();
                let relative = check_volume(&grid, &dm);
                // Coarse on purpose (the box is 16 steps wide): MC cuts its edges and the
                // wall rule rounds its vertical edges by up to a quarter step.
                assert!(relative < 0.03, "{name} along {direction:?}: {relative}");
                // Rays grazing the surface have intervals shorter than a step: lost.
                assert!(dm.lost_volume < 0.01 * GridStats::of(&grid).volume, "{name}");
                assert_eq!(dm.filled_gaps, 0, "{name}");
            }
        }
    }

    /// The interpolated crossings across the rays: on a sphere of radius 20 steps, vertices
    /// lie 0.096 steps from the sphere (root mean square) and normals 5.5 degrees from it on
    /// average; halfway crossings (the dexel volume's cell boundaries) give 0.17 steps and
    /// 19 degrees.
    #[test]
    fn a_sphere_mesh_follows_the_sphere() {
        let c = [0.013, 0.021, -0.3];
        let grid = grid_of(icosphere(c, 1.0, 6), [0.0, 0.0, 1.0], 0.05);
        let mesh = mesh_from_dexels(&grid, &Progress::new()).unwrap().mesh;
        let distance = |p: Vec3| norm(sub(p, c)) - 1.0;
        let rms = (mesh.vertices.iter().map(|&v| distance(v).powi(2)).sum::<f64>()
            / mesh.vertices.len() as f64)
            .sqrt();
        let mean_angle = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, d] = t.map(|v| mesh.vertices[v as usize]);
                let n = cross(sub(b, a), sub(d, a));
                let m = [0, 1, 2].map(|k| (a[k] + b[k] + d[k]) / 3.0 - c[k]);
                let cos = dot(n, m) / (norm(n) * norm(m));
                cos.clamp(-1.0, 1.0).acos().to_degrees()
            })
            .sum::<f64>()
            / mesh.triangles.len() as f64;
        assert!(rms < 0.006 && mean_angle < 7.0, "rms {rms}, mean angle {mean_angle}");
    }

    /// Walls parallel to the rays: on a cylinder of radius 20 steps along the rays, the side
    /// vertices lie 0.13 steps from it (root mean square, 0.23 at most); halfway crossings
    /// (the dexel volume's cell boundaries) give 0.23 and 0.47.
    #[test]
    fn a_cylinder_wall_follows_the_cylinder() {
        let n = 256u32;
        let mut vertices = vec![[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]];
        for k in 0..n {
            let a = std::f64::consts::TAU * f64::from(k) / f64::from(n);
            vertices.push([a.cos(), a.sin(), 0.0]);
            vertices.push([a.cos(), a.sin(), 3.0]);
        }
        let mut triangles = Vec::new();
        for k in 0..n {
            let (b0, t0) = (2 + 2 * k, 3 + 2 * k);
            let (b1, t1) = (2 + 2 * ((k + 1) % n), 3 + 2 * ((k + 1) % n));
            triangles.extend([[0, b1, b0], [1, t0, t1], [b0, b1, t1], [b0, t1, t0]]);
        }
        let grid = grid_of(MeshBuffer { vertices, triangles }, [0.0, 0.0, 1.0], 0.05);
        let mesh = mesh_from_dexels(&grid, &Progress::new()).unwrap().mesh;
        let side: Vec<f64> = mesh
            .vertices
            .iter()
            .filter(|p| p[2] > 0.2 && p[2] < 2.8)
            .map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt() - 1.0)
            .collect();
        let rms = (side.iter().map(|d| d * d).sum::<f64>() / side.len() as f64).sqrt();
        let max = side.iter().fold(0f64, |m, d| m.max(d.abs()));
        assert!(rms < 0.008 && max < 0.014, "rms {rms}, max {max}");
    }

    /// Regression: the wall rule once pulled the sides of a wall one ray thick running
    /// diagonally a quarter step inward, to a quarter of its volume (a thin-walled tube lost
    /// 15%). Its columns touch only at corners, so each is a diamond of half a cell's area.
    #[test]
    fn a_diagonal_wall_one_ray_thick_keeps_its_diamonds() {
        // A plate 0.04 thick along the diagonal through the ray centres (n + 1/2) 0.05: the
        // neighbouring centres are 0.035 from its middle, so it holds one diagonal of them.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let plate = cuboid([-0.02, -1.0, 0.0], [0.02, 1.0, 1.0]);
        let plate = MeshBuffer {
            vertices: plate
                .vertices
                .iter()
                .map(|p| [1.025 + h * (p[0] + p[1]), 1.025 + h * (p[1] - p[0]), p[2]])
                .collect(),
            triangles: plate.triangles,
        };
        let grid = grid_of(plate, [0.0, 0.0, 1.0], 0.05);
        let dm = mesh_from_dexels(&grid, &Progress::new()).unwrap();
        let ratio = assert_closed_manifold(&dm.mesh) / GridStats::of(&grid).volume;
        assert!((0.4..0.55).contains(&ratio), "{ratio}");
    }

    #[test]
    fn the_mesh_passes_through_the_grid_endpoints() {
        let buffer =
            merge(&[icosphere([0.0, 0.0, 0.0], 1.0, 4), torus([0.0, 0.0, 0.9], 1.2, 0.3, 64, 32)]);
        let grid = grid_of(buffer, [0.0, 0.0, 1.0], 0.05);
        let dm = mesh_from_dexels(&grid, &Progress::new()).unwrap();
        let again = dexelize(
            &Mesh::new(dm.mesh.clone()).unwrap(),
            grid.frame(),
            &DexelizeOptions::default(),
            &Progress::new(),
        )
        .unwrap();
        assert_eq!(again.unbalanced_rays, 0);
        let margin = (EDGE_MARGIN * grid.frame().delta()) as f32;
        for r in 0..grid.rays() {
            let (a, b) = (grid.ray(r), again.grid.ray(r));
            assert_eq!(a.len(), b.len(), "ray {r}: {a:?} vs {b:?}");
            for (x, y) in a.iter().zip(b) {
                assert!((x - y).abs() <= margin + 1e-6, "ray {r}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn thin_intervals_are_lost_and_thin_gaps_closed_and_counted() {
        let f =
            Frame::axis_covering(&Aabb { min: [0.0; 3], max: [3.0, 1.0, 4.0] }, Axis::Z, 1.0, 0.0)
                .unwrap();
        // Level centres at 0.5, 1.5, 2.5, 3.5. Ray 0: [0.2, 2.7] and [2.8, 3.9] (the gap
        // holds no centre: closed); ray 1: [0.6, 1.4] (holds none: lost); ray 2: [1.2, 1.6]
        // and [1.9, 3.1] (closed gap).
        let g = DexelGrid::from_parts(
            f,
            [0.0, 4.0],
            vec![0, 4, 6, 10],
            vec![0.2, 2.7, 2.8, 3.9, 0.6, 1.4, 1.2, 1.6, 1.9, 3.1],
        )
        .unwrap();
        let dm = mesh_from_dexels(&g, &Progress::new()).unwrap();
        assert_eq!((dm.lost_intervals, dm.filled_gaps), (1, 2));
        assert!((dm.lost_volume - 0.8).abs() < 1e-6, "{}", dm.lost_volume);
        assert!((dm.filled_volume - 0.4).abs() < 1e-6, "{}", dm.filled_volume);
        check_volume(&g, &dm);
    }

    #[test]
    fn an_empty_grid_has_an_empty_mesh() {
        let f = Frame::axis_covering(&Aabb { min: [0.0; 3], max: [1.0; 3] }, Axis::Z, 0.5, 0.0)
            .unwrap();
        let dm = mesh_from_dexels(&DexelGrid::empty(f, [0.0, 1.0]), &Progress::new()).unwrap();
        assert!(dm.mesh.triangles.is_empty() && dm.mesh.vertices.is_empty());
    }

    #[test]
    fn cancelled_before_it_starts() {
        let grid = grid_of(icosphere([0.0; 3], 1.0, 2), [0.0, 0.0, 1.0], 0.1);
        let progress = Progress::new();
        progress.cancel();
        assert_eq!(mesh_from_dexels(&grid, &progress), Err(Error::Cancelled));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Unions of random boxes, with faces anywhere (on lattice planes too), touching and
        /// overlapping: always closed and manifold, and within the volume bound.
        #[test]
        fn random_unions_of_boxes_mesh_closed_and_manifold(
            boxes in prop::collection::vec(
                (0u8..16, 0u8..16, 0u8..16, 1u8..10, 1u8..10, 1u8..10, any::<bool>()), 1..7),
            direction in prop::sample::select(vec![[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [0.6, 0.0, 0.8]]),
        ) {
            let parts: Vec<MeshBuffer> = boxes
                .iter()
                .map(|&(x, y, z, dx, dy, dz, snap)| {
                    // On the lattice (quarter steps of 0.1) or off it.
                    let s = if snap { 0.025 } else { 0.0237 };
                    let min = [x, y, z].map(|c| f64::from(c) * s);
                    let max = [0, 1, 2].map(|k| min[k] + f64::from([dx, dy, dz][k]) * s);
                    cuboid(min, max)
                })
                .collect();
            let grid = grid_of(merge(&parts), direction, 0.1);
            let dm = mesh_from_dexels(&grid, &Progress::new()).unwrap();
            if !dm.mesh.triangles.is_empty() {
                check_volume(&grid, &dm);
            }
        }
    }
}
