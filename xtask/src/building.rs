//! `cargo xtask building OUT_DIR [--triangles N] [--rooms R] [--lights L] [--fine]`: an
//! office floor of any size, to measure jnd's memory and photon rate against scene size
//! (GitHub issue "Buildings, not boxes"): the bundled scenes are single rooms.
//!
//! Layout: an open-plan floor of rooms on a square grid (R rounded to the nearest square),
//! each 6 m × 6 m between wall centres and 3 m high. Interior walls 0.1 m thick stand on
//! the grid lines, each with a door 1 m wide and 2.1 m high at the middle of every room's
//! side, so light and photons pass from room to room; the outer shell (floor, ceiling,
//! outer walls) faces in. Surfaces are grids of about 1 m squares. Each room holds four
//! desks (1.6 m × 0.8 m, 0.75 m high) with a chair each, clear of the cross-shaped aisle
//! between its doors. The triangle budget is met with UV spheres ("vases") on the desks,
//! about 1000 triangles each, or 5000 with `--fine`; their tessellation and number are
//! chosen so the total is within 5 % of N. L isotropic 600 cd point lights (a plausible
//! office luminaire) are shared evenly among the rooms, 2.8 m up on a small grid in each.
//! Parts stand 1 mm apart so no two surfaces coincide.
//!
//! Units: metres and candela; +Y up and −Z forward, as glTF has them. Reflectances are
//! grey Lambertian: floor 0.2, walls 0.6, ceiling 0.8, desks 0.4, chairs 0.15, vases 0.5.
//! Nothing is random: the same request writes the same bytes.

use std::f32::consts::PI;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::gltf_writer::GltfWriter;
use crate::scenes::{Tri, block, room_shell, sphere_patch, yaw_then_pitch};

const GENERATOR: &str = "jnd xtask building";
const USAGE: &str = "usage: cargo xtask building OUT_DIR [--triangles N] [--rooms R] [--lights L] [--fine]";

/// Distance between wall centres (m).
const ROOM: f32 = 6.0;
const HEIGHT: f32 = 3.0;
const WALL: f32 = 0.1;
const DOOR_WIDTH: f32 = 1.0;
const DOOR_HEIGHT: f32 = 2.1;
/// Size of the squares the walls, floor and ceiling are made of (m).
const CELL: f32 = 1.0;
/// Between parts that would otherwise touch, so no surfaces coincide.
const GAP: f32 = 0.001;
const LIGHT_HEIGHT: f32 = 2.8;
const LIGHT_CANDELA: f32 = 600.0;
const DESK_TOP: f32 = 0.75;
const DESK_HALF: [f32; 2] = [0.8, 0.4];
/// Desk centres in a room (x, z from its corner): clear of the aisles joining the doors,
/// which run through the middle (2.5 m to 3.5 m) both ways.
const DESKS: [[f32; 2]; 4] = [[1.6, 1.5], [4.4, 1.5], [1.6, 4.5], [4.4, 4.5]];
/// A vase's radius at most (m): smaller when many share a desk.
const VASE_RADIUS: f32 = 0.12;

/// What to build.
pub struct Request {
    pub triangles: usize,
    pub rooms: usize,
    /// One per room when `None`.
    pub lights: Option<usize>,
    /// Few vases of about 5000 triangles rather than many of about 1000.
    pub fine: bool,
}

/// What was written.
pub struct Building {
    pub gltf: PathBuf,
    pub triangles: usize,
    pub rooms: usize,
    pub lights: usize,
    pub vases: usize,
    pub triangles_per_vase: usize,
}

/// Parses the command line, writes the building and says what it wrote.
pub fn run(args: &[String]) -> Result<()> {
    let mut dir = None;
    let mut request = Request { triangles: 1_000_000, rooms: 64, lights: None, fine: false };
    let mut rest = args.iter();
    while let Some(a) = rest.next() {
        match a.as_str() {
            "--triangles" => request.triangles = number(a, rest.next())?,
            "--rooms" => request.rooms = number(a, rest.next())?,
            "--lights" => request.lights = Some(number(a, rest.next())?),
            "--fine" => request.fine = true,
            other if other.starts_with("--") => bail!("unknown argument `{other}`; {USAGE}"),
            other if dir.is_none() => dir = Some(PathBuf::from(other)),
            other => bail!("a second OUT_DIR `{other}`; {USAGE}"),
        }
    }
    let dir = dir.context(USAGE)?;
    let b = write(&dir, &request)?;
    let side = b.rooms.isqrt();
    println!("triangles: {}", b.triangles);
    println!("rooms: {} ({side} × {side})", b.rooms);
    println!("lights: {} of {LIGHT_CANDELA} cd", b.lights);
    println!("vases: {} of {} triangles", b.vases, b.triangles_per_vase);
    println!("wrote {}", b.gltf.display());
    Ok(())
}

/// A whole number after `flag` (underscores allowed, as in 1_000_000), at least 1.
fn number(flag: &str, value: Option<&String>) -> Result<usize> {
    let v = value.with_context(|| format!("{flag} needs a number; {USAGE}"))?;
    let n: usize = v.replace('_', "").parse().with_context(|| format!("{flag} {v}: not a whole number"))?;
    if n == 0 {
        bail!("{flag} must be at least 1");
    }
    Ok(n)
}

/// Writes `dir/building-<tag>.gltf` and its `.bin`, the tag naming the request's size.
pub fn write(dir: &Path, request: &Request) -> Result<Building> {
    let side = ((request.rooms as f64).sqrt().round() as usize).max(1);
    let rooms = side * side;
    let lights = request.lights.unwrap_or(rooms);
    let mut w = Counted { gltf: GltfWriter::default(), triangles: 0 };
    let floor = w.gltf.lambertian("floor 0.2", [0.2; 3], None);
    let walls = w.gltf.lambertian("walls 0.6", [0.6; 3], None);
    let ceiling = w.gltf.lambertian("ceiling 0.8", [0.8; 3], None);
    let desks = w.gltf.lambertian("desks 0.4", [0.4; 3], None);
    let chairs = w.gltf.lambertian("chairs 0.15", [0.15; 3], None);
    let vase_grey = w.gltf.lambertian("vases 0.5", [0.5; 3], None);

    let extent = side as f32 * ROOM;
    for (k, tris) in room_shell([0.0; 3], [extent, HEIGHT, extent], CELL).iter().enumerate() {
        match k {
            2 => w.mesh("floor", tris, floor),
            3 => w.mesh("ceiling", tris, ceiling),
            _ => w.mesh(&format!("outer wall {k}"), tris, walls),
        }
    }
    w.mesh("interior walls", &interior_walls(side), walls);
    for r in 0..rooms {
        let corner = room_corner(side, r);
        let mut desk_tris = Vec::new();
        let mut chair_tris = Vec::new();
        for [x, z] in DESKS.map(|[x, z]| [corner[0] + x, corner[1] + z]) {
            desk_tris.extend(desk(x, z));
            // Chairs on the aisle side of their desk, facing it.
            let towards_aisle = if z - corner[1] < ROOM / 2.0 { 1.0 } else { -1.0 };
            chair_tris.extend(chair(x, z + towards_aisle * 0.7, towards_aisle));
        }
        w.mesh(&format!("desks {r}"), &desk_tris, desks);
        w.mesh(&format!("chairs {r}"), &chair_tris, chairs);
    }

    let fixed = w.triangles;
    let target = if request.fine { 5000 } else { 1000 };
    let (count, unit) = vase_tessellation(fixed, request.triangles, target)?;
    let per_desk = share(count, DESKS.len() * rooms);
    let (cols, rows) = grid(per_desk.iter().copied().max().unwrap_or(0), DESK_HALF[0] / DESK_HALF[1]);
    let radius = VASE_RADIUS.min(0.4 * (2.0 * DESK_HALF[0] / cols as f32).min(2.0 * DESK_HALF[1] / rows as f32));
    for r in 0..rooms {
        let corner = room_corner(side, r);
        let mut tris = Vec::new();
        for (d, [x, z]) in DESKS.iter().enumerate() {
            for k in 0..per_desk[DESKS.len() * r + d] {
                let centre = [
                    corner[0] + x - DESK_HALF[0] + (2 * (k % cols) + 1) as f32 * DESK_HALF[0] / cols as f32,
                    DESK_TOP + GAP + radius,
                    corner[1] + z - DESK_HALF[1] + (2 * (k / cols) + 1) as f32 * DESK_HALF[1] / rows as f32,
                ];
                tris.extend(unit.iter().map(|t| t.map(|v| std::array::from_fn(|c| centre[c] + radius * v[c]))));
            }
        }
        if !tris.is_empty() {
            w.mesh(&format!("vases {r}"), &tris, vase_grey);
        }
    }

    for (r, n) in share(lights, rooms).into_iter().enumerate() {
        let corner = room_corner(side, r);
        let (cols, rows) = grid(n, 1.0);
        for k in 0..n {
            let x = corner[0] + (k % cols) as f32 * ROOM / cols as f32 + ROOM / (2 * cols) as f32;
            let z = corner[1] + (k / cols) as f32 * ROOM / rows as f32 + ROOM / (2 * rows) as f32;
            w.gltf.point_light(&format!("luminaire {r} {k} {LIGHT_CANDELA} cd"), [x, LIGHT_HEIGHT, z], LIGHT_CANDELA);
        }
    }
    // In the first room's corner, looking diagonally across it (yaw −135° turns −z onto
    // +x +z) towards its two doors and the rooms beyond.
    w.gltf.camera("overview", [0.4, 1.6, 0.4], yaw_then_pitch(-135.0, -10.0), 1.2);

    let name = format!(
        "building-{}-{rooms}r-{lights}l{}",
        size_tag(request.triangles),
        if request.fine { "-fine" } else { "" }
    );
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let triangles = w.triangles;
    w.gltf.write(dir, &name, GENERATOR)?;
    Ok(Building {
        gltf: dir.join(format!("{name}.gltf")),
        triangles,
        rooms,
        lights,
        vases: count,
        triangles_per_vase: unit.len(),
    })
}

/// The writer and the number of triangles given it.
struct Counted {
    gltf: GltfWriter,
    triangles: usize,
}

impl Counted {
    fn mesh(&mut self, name: &str, tris: &[Tri], material: usize) {
        self.triangles += tris.len();
        self.gltf.mesh(name, tris, material);
    }
}

/// The (x, z) corner of room `r`, numbered along x first.
fn room_corner(side: usize, r: usize) -> [f32; 2] {
    [(r % side) as f32 * ROOM, (r / side) as f32 * ROOM]
}

/// "1m", "100k" or the plain number, for file names.
fn size_tag(n: usize) -> String {
    match n {
        n if n.is_multiple_of(1_000_000) => format!("{}m", n / 1_000_000),
        n if n.is_multiple_of(1000) => format!("{}k", n / 1000),
        n => n.to_string(),
    }
}

/// How many of `items` go to each of `bins`, as evenly as whole numbers allow: item j to
/// bin ⌊j · bins / items⌋.
fn share(items: usize, bins: usize) -> Vec<usize> {
    (0..bins).map(|b| ((b + 1) * items).div_ceil(bins) - (b * items).div_ceil(bins)).collect()
}

/// Columns and rows of a grid of at least `count` cells, about `aspect` times as many
/// columns as rows.
fn grid(count: usize, aspect: f32) -> (usize, usize) {
    let cols = ((count as f32 * aspect).sqrt().ceil() as usize).clamp(1, count.max(1));
    (cols, count.div_ceil(cols).max(1))
}

/// How many vases, and the unit sphere (normals out) each is, so that with the `fixed`
/// triangles of the rest the total comes within 1 % of `budget` (else as near as it can),
/// each vase as near `target` triangles as that allows and within a factor 1.4 of it.
fn vase_tessellation(fixed: usize, budget: usize, target: usize) -> Result<(usize, Vec<Tri>)> {
    if fixed >= budget {
        bail!("the walls and furniture alone have {fixed} triangles, more than the {budget} asked for");
    }
    let spare = budget - fixed;
    let candidates: Vec<(usize, usize, Vec<Tri>)> = (4..=100)
        .map(|n| sphere_patch(PI, (0.0, 2.0 * PI), n, 2 * n))
        .filter(|s| (0.7..=1.4).contains(&(s.len() as f64 / target as f64)))
        .map(|s| {
            let count = ((spare as f64 / s.len() as f64).round() as usize).max(1);
            (budget.abs_diff(fixed + count * s.len()), count, s)
        })
        .collect();
    let close = candidates.iter().filter(|c| 100 * c.0 <= budget).min_by_key(|c| c.2.len().abs_diff(target));
    let (error, count, unit) =
        close.or_else(|| candidates.iter().min_by_key(|c| c.0)).cloned().expect("some tessellation in range");
    if 20 * error > budget {
        bail!("cannot come within 5 % of {budget} triangles with vases of about {target}: the rest has {fixed}");
    }
    // sphere_patch faces the centre; vases face out.
    Ok((count, unit.into_iter().map(|[a, b, c]| [a, c, b]).collect()))
}

/// The walls on the grid lines inside the building, a door in each room's side.
fn interior_walls(side: usize) -> Vec<Tri> {
    let extent = side as f32 * ROOM;
    let doors: Vec<f32> = (0..side).map(|i| (i as f32 + 0.5) * ROOM).collect();
    let mut tris = Vec::new();
    for line in 1..side {
        let at = line as f32 * ROOM;
        // Walls across x run the building's length; those across z stop short of them.
        tris.extend(wall(false, at, GAP, extent - GAP, &doors));
        for (i, &door) in doors.iter().enumerate() {
            let from = if i == 0 { GAP } else { i as f32 * ROOM + WALL / 2.0 + GAP };
            let to = if i + 1 == side { extent - GAP } else { (i + 1) as f32 * ROOM - WALL / 2.0 - GAP };
            tris.extend(wall(true, at, from, to, &[door]));
        }
    }
    tris
}

/// A wall running along x (`along_x`) or z, centred on `at` across it, from `from` to `to`,
/// with a door centred on each of `doors`: full-height pieces between them, a lintel over
/// each.
fn wall(along_x: bool, at: f32, from: f32, to: f32, doors: &[f32]) -> Vec<Tri> {
    let mut spans = Vec::new();
    let mut start = from;
    for &d in doors {
        let (a, b) = (d - DOOR_WIDTH / 2.0, d + DOOR_WIDTH / 2.0);
        spans.push((start, a, GAP));
        spans.push((a + GAP, b - GAP, DOOR_HEIGHT));
        start = b;
    }
    spans.push((start, to, GAP));
    let (lo, hi) = (at - WALL / 2.0, at + WALL / 2.0);
    spans
        .into_iter()
        .flat_map(|(s, e, bottom)| {
            let (min, max) = if along_x {
                ([s, bottom, lo], [e, HEIGHT - GAP, hi])
            } else {
                ([lo, bottom, s], [hi, HEIGHT - GAP, e])
            };
            // room_shell faces in; a wall faces out.
            room_shell(min, max, CELL).concat().into_iter().map(|[a, b, c]| [a, c, b])
        })
        .collect()
}

/// A desk centred on (x, z): a top and four legs.
fn desk(x: f32, z: f32) -> Vec<Tri> {
    let [hx, hz] = DESK_HALF;
    let mut tris = block([x - hx, DESK_TOP - 0.03, z - hz], [x + hx, DESK_TOP, z + hz]);
    for (dx, dz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (lx, lz) = (x + dx * (hx - 0.04), z + dz * (hz - 0.04));
        tris.extend(block([lx - 0.02, GAP, lz - 0.02], [lx + 0.02, DESK_TOP - 0.03 - GAP, lz + 0.02]));
    }
    tris
}

/// A chair centred on (x, z), its back on the side `back` (±1) along z.
fn chair(x: f32, z: f32, back: f32) -> Vec<Tri> {
    let mut tris = block([x - 0.22, 0.43, z - 0.22], [x + 0.22, 0.47, z + 0.22]);
    let bz = z + back * 0.2;
    tris.extend(block([x - 0.22, 0.47 + GAP, bz - 0.02], [x + 0.22, 0.95, bz + 0.02]));
    for (dx, dz) in [(-0.2, -0.2), (0.17, -0.2), (-0.2, 0.17), (0.17, 0.17)] {
        tris.extend(block([x + dx, GAP, z + dz], [x + dx + 0.03, 0.43 - GAP, z + dz + 0.03]));
    }
    tris
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use jnd_scene::{Light, Ray, Scene};

    use super::*;

    fn small(dir: &Path, fine: bool) -> Building {
        write(dir, &Request { triangles: 100_000, rooms: 16, lights: Some(16), fine }).unwrap()
    }

    #[test]
    fn a_small_building_meets_its_triangle_budget_either_way() {
        let dir = tempfile::tempdir().unwrap();
        let (coarse, fine) = (small(dir.path(), false), small(dir.path(), true));
        for b in [&coarse, &fine] {
            assert!(b.triangles.abs_diff(100_000) <= 5000, "{} triangles", b.triangles);
        }
        assert!((700..=1400).contains(&coarse.triangles_per_vase), "{}", coarse.triangles_per_vase);
        assert!((3500..=7000).contains(&fine.triangles_per_vase), "{}", fine.triangles_per_vase);
        assert!(fine.vases < coarse.vases);
        assert!(coarse.gltf.ends_with("building-100k-16r-16l.gltf"), "{}", coarse.gltf.display());
        assert!(fine.gltf.ends_with("building-100k-16r-16l-fine.gltf"), "{}", fine.gltf.display());
    }

    #[test]
    fn the_building_loads_with_its_lights_triangles_and_camera() {
        let dir = tempfile::tempdir().unwrap();
        let b = small(dir.path(), false);
        let scene = Scene::load(&b.gltf).unwrap();
        assert_eq!(scene.triangles().len(), b.triangles);
        assert_eq!(scene.lights().len(), 16);
        let camera = scene.camera(Some("overview")).expect("an overview camera");
        assert!(camera.forward.x > 0.5 && camera.forward.z > 0.5 && camera.forward.y < 0.0, "{}", camera.forward);
        let bounds = scene.bounds();
        assert!((bounds.size() - Vec3::new(24.0, 3.0, 24.0)).abs().max_element() < 1e-4, "{bounds:?}");
    }

    #[test]
    fn every_light_hangs_inside_a_room_below_the_ceiling() {
        let dir = tempfile::tempdir().unwrap();
        let b = write(dir.path(), &Request { triangles: 100_000, rooms: 16, lights: Some(40), fine: false }).unwrap();
        let scene = Scene::load(&b.gltf).unwrap();
        let mut per_room = [0; 16];
        for light in scene.lights() {
            let Light::Point { position: p, intensity } = *light else { panic!("{light:?} is not a point light") };
            assert_eq!(intensity, [LIGHT_CANDELA; 3]);
            assert!(p.y > DOOR_HEIGHT && p.y < HEIGHT, "{p}");
            let (i, j) = ((p.x / ROOM).floor(), (p.z / ROOM).floor());
            assert!((0.0..4.0).contains(&i) && (0.0..4.0).contains(&j), "{p} is outside the building");
            let local = [p.x - i * ROOM, p.z - j * ROOM];
            assert!(local.iter().all(|&v| v > WALL / 2.0 && v < ROOM - WALL / 2.0), "{p} is in a wall");
            per_room[(i + 4.0 * j) as usize] += 1;
        }
        // 40 over 16 rooms: two or three in each.
        assert!(per_room.iter().all(|n| (2..=3).contains(n)), "{per_room:?}");
        assert_eq!(per_room.iter().sum::<i32>(), 40);
    }

    #[test]
    fn doors_join_neighbouring_rooms_and_walls_part_them_above() {
        let dir = tempfile::tempdir().unwrap();
        let scene = Scene::load(&small(dir.path(), false).gltf).unwrap();
        let hit = |from: Vec3, d: Vec3| scene.bvh().closest_hit(&Ray::new(from, d)).map(|h| h.distance);
        // From the middle of the first room along its aisles, through the doors at 1 m and
        // into the next room, unhindered for its whole width.
        for d in [Vec3::X, Vec3::Z] {
            let through = hit(Vec3::new(3.0, 1.0, 3.0), d).unwrap();
            assert!(through > 2.0 * ROOM, "a door is blocked: hit at {through} m along {d}");
            let above = hit(Vec3::new(3.0, 2.5, 3.0), d).unwrap();
            assert!((above - (ROOM / 2.0 - WALL / 2.0)).abs() < 1e-3, "no lintel: hit at {above} m along {d}");
        }
    }

    #[test]
    fn the_same_request_writes_the_same_bytes() {
        let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let request = Request { triangles: 20_000, rooms: 4, lights: None, fine: true };
        let (first, second) = (write(a.path(), &request).unwrap(), write(b.path(), &request).unwrap());
        for ext in ["gltf", "bin"] {
            let read = |g: &Path| std::fs::read(g.with_extension(ext)).unwrap();
            assert!(read(&first.gltf) == read(&second.gltf), "the .{ext} differs between runs");
        }
    }

    #[test]
    fn lights_and_vases_are_shared_evenly() {
        assert_eq!(share(10, 4), [3, 2, 3, 2]);
        assert_eq!(share(3, 6), [1, 0, 1, 0, 1, 0]);
        assert_eq!(share(8, 4), [2; 4]);
    }
}
