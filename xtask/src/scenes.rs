//! The bundled glTF scenes. Units: metres, candela, cd/m²; provenance in `scenes/README.md`.

use std::f32::consts::PI;
use std::path::Path;

use anyhow::Result;

use crate::gltf_writer::GltfWriter;

pub(crate) type Tri = [[f32; 3]; 3];

const GENERATOR: &str = "jnd xtask scenes";

/// Writes every glTF scene into `dir`.
pub fn write_all(dir: &Path) -> Result<()> {
    analytic_cube(dir)?;
    sphere(dir)?;
    mirror_hemisphere(dir)?;
    mirror_quarter_sphere(dir)?;
    cornell_box(dir)?;
    point_room(dir)?;
    walkthrough(dir)?;
    theater(dir)?;
    office(dir)?;
    Ok(())
}

/// The twelve triangles of an axis-aligned block, normals facing out.
pub(crate) fn block(min: [f32; 3], max: [f32; 3]) -> Vec<Tri> {
    let c = |i: usize| {
        [
            if i & 1 == 0 { min[0] } else { max[0] },
            if i & 2 == 0 { min[1] } else { max[1] },
            if i & 4 == 0 { min[2] } else { max[2] },
        ]
    };
    let mid = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, (min[2] + max[2]) / 2.0];
    [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]]
        .iter()
        .flat_map(|f| {
            let [a, b, cc, d] = f.map(c);
            [orient([a, b, cc], mid, true), orient([a, cc, d], mid, true)]
        })
        .collect()
}

/// The inside of the box `min`–`max`, each face a grid of squares of about `cell` metres,
/// normals facing in; returned per face (−x, +x, floor, ceiling, −z, +z).
pub(crate) fn room_shell(min: [f32; 3], max: [f32; 3], cell: f32) -> Vec<Vec<Tri>> {
    let centre = [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, (min[2] + max[2]) / 2.0];
    let mut faces = Vec::new();
    for (axis, at_max) in [(0usize, false), (0, true), (1, false), (1, true), (2, false), (2, true)] {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        let (na, nb) = (
            ((max[a] - min[a]) / cell).round().max(1.0) as usize,
            ((max[b] - min[b]) / cell).round().max(1.0) as usize,
        );
        let at = |i: usize, j: usize| {
            let mut p = [0.0f32; 3];
            p[axis] = if at_max { max[axis] } else { min[axis] };
            p[a] = min[a] + (max[a] - min[a]) * i as f32 / na as f32;
            p[b] = min[b] + (max[b] - min[b]) * j as f32 / nb as f32;
            p
        };
        let mut tris = Vec::new();
        for i in 0..na {
            for j in 0..nb {
                let (p00, p10, p11, p01) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                tris.push(orient([p00, p10, p11], centre, false));
                tris.push(orient([p00, p11, p01], centre, false));
            }
        }
        faces.push(tris);
    }
    faces
}

/// The inside of the room from the origin to `size` in squares of about `cell` metres, one
/// mesh per face, with the `[wall, floor, ceiling]` materials.
fn room(w: &mut GltfWriter, size: [f32; 3], cell: f32, [wall, floor, ceiling]: [usize; 3]) {
    for (k, tris) in room_shell([0.0; 3], size, cell).iter().enumerate() {
        let (name, m) = match k {
            2 => ("floor", floor),
            3 => ("ceiling", ceiling),
            _ => ("wall", wall),
        };
        w.mesh(&format!("{name} {k}"), tris, m);
    }
}

/// A furnished room in the spirit of the POINT scene of Myszkowski (2002): 5 m × 3 m × 4 m, walls in
/// 0.25 m elements, a table with four chairs, a sofa and a bookshelf with 96 books, lit
/// by a 600 cd ceiling lamp and a 150 cd reading lamp (direct and interreflected light
/// both matter: the walls and ceiling are light).
pub fn point_room(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    furnished_room(&mut w);
    w.camera("camera", [2.5, 1.6, 3.9], [0.0, 0.0, 0.0, 1.0], 1.0);
    w.write(dir, "point-room", GENERATOR)
}

/// The furnished room of [`point_room`] with a wall mirror (1.2 m × 1.4 m, ρ = 0.9) on the
/// back wall and a lacquered glossy box on the table, walked through by an animated camera:
/// 8 s (201 frames at 25 fps, about 0.7 m/s) from the door along the back of the table,
/// turning towards the mirror, then between the sofa and the table while turning to the
/// bookshelf, with the chairs and table disoccluding the floor and walls behind them.
/// The translation is a CUBICSPLINE through four keys with Catmull–Rom tangents, the
/// rotation a LINEAR yaw and pitch.
pub fn walkthrough(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    furnished_room(&mut w);
    let mirror = w.mirror("wall mirror", 0.9);
    w.mesh("wall mirror", &block([1.0, 0.8, 0.0], [2.2, 2.2, 0.02]), mirror);
    let lacquer = w.glossy("red lacquer", [0.5, 0.06, 0.04], 0.3);
    w.mesh("lacquered box", &block([2.3, 0.76, 1.8], [2.7, 1.0, 2.1]), lacquer);
    let times = [0.0f32, 2.5, 5.0, 8.0];
    let positions = [[4.4f32, 1.6, 3.7], [2.6, 1.55, 3.6], [1.3, 1.5, 2.9], [1.3, 1.5, 1.0]];
    let yaw_pitch = [(25.0f32, -8.0f32), (10.0, -10.0), (40.0, -8.0), (-60.0, -12.0)];
    let rotations: Vec<[f32; 4]> = yaw_pitch.iter().map(|&(yaw, pitch)| yaw_then_pitch(yaw, pitch)).collect();
    w.animated_camera("walkthrough", &times, &positions, &rotations, 1.0);
    w.write(dir, "walkthrough", GENERATOR)
}

/// The unit quaternion (x, y, z, w) of a turn of `yaw` degrees about +Y after a tilt of
/// `pitch` degrees about +X.
pub(crate) fn yaw_then_pitch(yaw: f32, pitch: f32) -> [f32; 4] {
    let (y, p) = (0.5 * yaw.to_radians(), 0.5 * pitch.to_radians());
    let (qy, qp) = ([0.0, y.sin(), 0.0, y.cos()], [p.sin(), 0.0, 0.0, p.cos()]);
    // qy · qp
    [
        qy[3] * qp[0] + qy[0] * qp[3] + qy[1] * qp[2] - qy[2] * qp[1],
        qy[3] * qp[1] - qy[0] * qp[2] + qy[1] * qp[3] + qy[2] * qp[0],
        qy[3] * qp[2] + qy[0] * qp[1] - qy[1] * qp[0] + qy[2] * qp[3],
        qy[3] * qp[3] - qy[0] * qp[0] - qy[1] * qp[1] - qy[2] * qp[2],
    ]
}

/// The furnished room's geometry and lights.
fn furnished_room(w: &mut GltfWriter) {
    let wall = w.lambertian("wall paint", [0.72, 0.70, 0.66], None);
    let ceiling = w.lambertian("ceiling paint", [0.82, 0.82, 0.82], None);
    let floor = w.lambertian("oak floor", [0.45, 0.30, 0.18], None);
    let wood = w.lambertian("dark wood", [0.25, 0.15, 0.09], None);
    let fabric = w.lambertian("blue fabric", [0.10, 0.18, 0.40], None);
    room(w, [5.0, 3.0, 4.0], 0.25, [wall, floor, ceiling]);
    let mut furniture: Vec<Tri> = block([1.8, 0.72, 1.5], [3.2, 0.76, 2.5]);
    for (x, z) in [(1.85, 1.55), (3.1, 1.55), (1.85, 2.4), (3.1, 2.4)] {
        furniture.extend(block([x, 0.0, z], [x + 0.05, 0.72, z + 0.05]));
    }
    for (x, z, back) in [(2.2, 1.0, -1.0f32), (2.8, 1.0, -1.0), (2.2, 3.0, 1.0), (2.8, 3.0, 1.0)] {
        furniture.extend(block([x - 0.22, 0.43, z - 0.22], [x + 0.22, 0.47, z + 0.22]));
        let bz = z + back * 0.2;
        furniture.extend(block([x - 0.22, 0.47, bz - 0.02], [x + 0.22, 0.95, bz + 0.02]));
        for (dx, dz) in [(-0.2, -0.2), (0.17, -0.2), (-0.2, 0.17), (0.17, 0.17)] {
            furniture.extend(block([x + dx, 0.0, z + dz], [x + dx + 0.03, 0.43, z + dz + 0.03]));
        }
    }
    w.mesh("table and chairs", &furniture, wood);
    let mut sofa = block([0.2, 0.0, 0.5], [0.9, 0.45, 3.0]);
    sofa.extend(block([0.05, 0.0, 0.5], [0.2, 0.9, 3.0]));
    sofa.extend(block([0.2, 0.0, 0.3], [0.9, 0.65, 0.5]));
    sofa.extend(block([0.2, 0.0, 3.0], [0.9, 0.65, 3.2]));
    w.mesh("sofa", &sofa, fabric);
    let mut shelf = Vec::new();
    for k in 0..5 {
        let y = 0.02 + 0.5 * k as f32;
        shelf.extend(block([4.6, y, 1.0], [4.95, y + 0.03, 3.0]));
    }
    shelf.extend(block([4.6, 0.0, 0.97], [4.95, 2.05, 1.0]));
    shelf.extend(block([4.6, 0.0, 3.0], [4.95, 2.05, 3.03]));
    let mut books = Vec::new();
    for k in 0..4 {
        let y = 0.05 + 0.5 * k as f32;
        for b in 0..24 {
            let z = 1.02 + b as f32 * 0.082;
            let h = 0.22 + 0.08 * ((b * 7 + k * 3) % 5) as f32 / 4.0;
            books.push(block([4.65, y, z], [4.9, y + h, z + 0.07]));
        }
    }
    w.mesh("bookshelf", &shelf, wood);
    w.mesh("books", &books.concat(), fabric);
    w.point_light("ceiling lamp 600 cd", [2.5, 2.7, 2.0], 600.0);
    w.point_light("reading lamp 150 cd", [0.6, 1.4, 0.35], 150.0);
}

/// A theatre hall for scale, in the spirit of the THEATER scene of Myszkowski (2002) (581 lights): 30 m wide,
/// 12 m high, 40 m deep, a stage, 20 rows of 40 seats, 576 ceiling downlights (24 × 24
/// isotropic 60 cd) and 5 spots of 20 000 cd on the stage.
pub fn theater(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    let wall = w.lambertian("hall walls", [0.55, 0.45, 0.40], None);
    let floor = w.lambertian("carpet", [0.30, 0.08, 0.08], None);
    let seat = w.lambertian("seat velvet", [0.45, 0.05, 0.07], None);
    let stage_wood = w.lambertian("stage", [0.35, 0.22, 0.12], None);
    let shell = room_shell([-15.0, 0.0, 0.0], [15.0, 12.0, 40.0], 2.0);
    for (k, tris) in shell.iter().enumerate() {
        w.mesh(&format!("hall {k}"), tris, if k == 2 { floor } else { wall });
    }
    w.mesh("stage", &block([-12.0, 0.0, 0.0], [12.0, 1.2, 8.0]), stage_wood);
    let mut seats = Vec::new();
    for row in 0..20 {
        let z = 11.0 + 1.1 * row as f32;
        let rise = 0.15 * row as f32;
        for s in 0..40 {
            let x = -12.0 + 0.6 * s as f32;
            seats.extend(block([x + 0.05, rise + 0.42, z], [x + 0.55, rise + 0.5, z + 0.5]));
            seats.extend(block([x + 0.05, rise + 0.5, z + 0.5], [x + 0.55, rise + 1.0, z + 0.58]));
        }
    }
    w.mesh("seats", &seats, seat);
    for i in 0..24 {
        for j in 0..24 {
            let (x, z) = (-13.8 + 1.2 * i as f32, 1.0 + 1.6 * j as f32);
            w.point_light(&format!("downlight {i} {j}"), [x, 11.5, z], 60.0);
        }
    }
    for k in 0..5 {
        let x = -8.0 + 4.0 * k as f32;
        w.spot_light(&format!("stage spot {k}"), [x, 10.0, 14.0], [-x * 0.3, -8.8, -10.0], 20_000.0, (0.15, 0.25));
    }
    w.camera("camera", [0.0, 5.0, 38.0], [0.0, 0.0, 0.0, 1.0], 0.9);
    w.write(dir, "theater", GENERATOR)
}

/// A furnished office for validating lux against an established program: 6 m × 3 m × 5 m,
/// two desks, a cabinet, a partition casting shadows, a wall mirror (ρ = 0.85) on the back
/// wall, four goniometric downlights of one asymmetric profile (`office-downlight.ies`,
/// three of them turned about the vertical), a luminous ceiling panel, an isotropic point
/// light and a spot aimed at the mirror, whose reflected beam falls across the work plane.
/// Every surface is neutral grey, so illuminance does not depend on how a program turns
/// colour into luminance; nothing touches anything else (1 mm gaps), so no surfaces
/// coincide. Writes `office-sensors.csv`: 47 sensors on the work plane (one on the cabinet),
/// in the mirror's beam, on the walls and facing the mirror.
pub fn office(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    let wall = w.lambertian("wall paint 0.6", [0.6; 3], None);
    let ceiling = w.lambertian("ceiling paint 0.8", [0.8; 3], None);
    let floor = w.lambertian("carpet 0.3", [0.3; 3], None);
    let furniture = w.lambertian("furniture 0.45", [0.45; 3], None);
    let panel = w.lambertian("partition 0.5", [0.5; 3], None);
    let mirror = w.mirror("wall mirror 0.85", 0.85);
    let luminous = w.emitter("ceiling panel 1500 cd/m2", [0.0; 3], [1.0; 3], 1500.0);
    room(&mut w, [6.0, 3.0, 5.0], 0.5, [wall, floor, ceiling]);
    const GAP: f32 = 0.001;
    w.mesh("partition", &block([2.95, GAP, GAP], [3.05, 1.7, 2.6]), panel);
    let mut desks = Vec::new();
    for x in [0.8f32, 3.8] {
        desks.extend(block([x, 0.70, 1.0], [x + 1.6, 0.74, 1.8]));
        for (dx, dz) in [(0.02, 0.02), (1.54, 0.02), (0.02, 0.74), (1.54, 0.74)] {
            desks.extend(block([x + dx, GAP, 1.0 + dz], [x + dx + 0.04, 0.70 - GAP, 1.0 + dz + 0.04]));
        }
    }
    desks.extend(block([0.2, GAP, 3.6], [0.7, 1.2, 4.6]));
    w.mesh("desks and cabinet", &desks, furniture);
    // The mirror 5 mm off the back wall, facing the room; the panel 2 mm below the ceiling.
    let z = 5.0 - 0.005;
    let mirror_corners = [[1.8, 0.8, z], [3.6, 0.8, z], [3.6, 2.2, z], [1.8, 2.2, z]];
    w.mesh("wall mirror", &rectangle(mirror_corners, [2.7, 1.5, 0.0]), mirror);
    let y = 3.0 - 0.002;
    let panel_corners = [[2.7, y, 3.9], [3.3, y, 3.9], [3.3, y, 4.5], [2.7, y, 4.5]];
    w.mesh("ceiling panel", &rectangle(panel_corners, [3.0, 0.0, 4.2]), luminous);
    jnd_image::write_bytes_atomically(&dir.join("office-downlight.ies"), office_downlight_ies().as_bytes())?;
    // Nadir down: −90° about x turns the light's −z onto −y; then a turn about the vertical.
    for (k, (x, z, yaw)) in
        [(1.5f32, 1.4f32, 0.0f32), (4.5, 1.4, 90.0), (1.5, 3.6, 200.0), (4.5, 3.6, -35.0)].into_iter().enumerate()
    {
        let down = yaw_then_pitch(yaw, -90.0);
        w.ies_light(&format!("downlight {k}"), [x, 2.9, z], down, "office-downlight.ies", 1.0);
    }
    w.point_light("desk lamp 80 cd", [5.3, 1.3, 4.3], 80.0);
    w.spot_light("mirror spot 3000 cd", [2.7, 2.6, 2.2], [0.0, -1.1, 2.795], 3000.0, (0.2, 0.3));
    w.camera("camera", [5.6, 1.7, 0.4], yaw_then_pitch(150.0, -12.0), 1.1);
    w.write(dir, "office", GENERATOR)?;
    let mut sensors = String::from("x,y,z,nx,ny,nz\n");
    for i in 0..6 {
        for j in 0..5 {
            let (x, z) = (0.5 + i as f32, 0.5 + j as f32);
            // Over the cabinet the work-plane point would lie inside it: 5 cm above its top.
            let y = if (0.2..0.7).contains(&x) && (3.6..4.6).contains(&z) { 1.25 } else { 0.8 };
            sensors += &format!("{x},{y},{z},0,1,0\n");
        }
    }
    for z in [2.6f32, 2.9, 3.2, 3.5, 3.8] {
        sensors += &format!("2.7,0.8,{z},0,1,0\n");
    }
    sensors += "2.1,0.8,3.2,0,1,0\n3.3,0.8,3.2,0,1,0\n";
    for line in [
        "0.02,1.5,1.5,1,0,0",
        "0.02,1.5,3,1,0,0",
        "5.98,1.5,1.5,-1,0,0",
        "5.98,1.5,3.5,-1,0,0",
        "1,1.5,0.02,0,0,1",
        "4.5,1.5,0.02,0,0,1",
        "0.8,1.5,4.98,0,0,-1",
        "4.6,1.5,4.98,0,0,-1",
        "2.7,1.4,2,0,0,1",
        "2,1.2,3,0,0,1",
    ] {
        sensors += line;
        sensors.push('\n');
    }
    jnd_image::write_bytes_atomically(&dir.join("office-sensors.csv"), sensors.as_bytes())?;
    Ok(())
}

/// The office's downlight: type C photometry, γ 0°–90° in 5° steps, C 0°–360° in 22.5°
/// steps, `I = 400 cos^1.5 γ · (1 + 0.4 cos C + 0.2 sin C + 0.1 cos 2C)` cd before the file's
/// candela multiplier 1.25 and ballast factor 0.9: asymmetric, every quadrant different
/// (C = 45°, 135°, 225°, 315° give 1.42, 0.86, 0.58, 1.14 times the mean), so a profile
/// mirrored or turned comes out wrong.
fn office_downlight_ies() -> String {
    let gammas: Vec<f32> = (0..=18).map(|i| 5.0 * i as f32).collect();
    let cs: Vec<f32> = (0..=16).map(|i| 22.5 * i as f32).collect();
    let mut text = String::from(
        "IESNA:LM-63-2002\n[TEST] jnd office validation downlight\n[MANUFAC] jnd xtask scenes\n\
         [LUMCAT] JND-OFFICE-1\n[LUMINAIRE] asymmetric downlight, analytic profile\nTILT=NONE\n",
    );
    // lamps, lumens per lamp (-1: absolute photometry), multiplier, vertical and horizontal
    // angle counts, photometric type C, units (2: metres), width, length, height.
    text += &format!("1 -1 1.25 {} {} 1 2 0 0 0\n", gammas.len(), cs.len());
    // ballast factor, future use, input watts.
    text += "0.9 1 20\n";
    let join = |v: &[String]| v.join(" ");
    text += &join(&gammas.iter().map(|g| format!("{g}")).collect::<Vec<_>>());
    text.push('\n');
    text += &join(&cs.iter().map(|c| format!("{c}")).collect::<Vec<_>>());
    text.push('\n');
    for c in &cs {
        let cr = c.to_radians();
        let shape = 1.0 + 0.4 * cr.cos() + 0.2 * cr.sin() + 0.1 * (2.0 * cr).cos();
        let row: Vec<String> =
            gammas.iter().map(|g| format!("{:.3}", 400.0 * g.to_radians().cos().max(0.0).powf(1.5) * shape)).collect();
        text += &join(&row);
        text.push('\n');
    }
    text
}

/// The two triangles of the planar quadrilateral `corners` (in order round it), facing
/// `towards`.
fn rectangle(corners: [[f32; 3]; 4], towards: [f32; 3]) -> Vec<Tri> {
    let [p, q, r, s] = corners;
    vec![orient([p, q, r], towards, false), orient([p, r, s], towards, false)]
}

/// Orients `t` so its normal points towards `inside` (or away, for `outward`).
fn orient(t: Tri, reference: [f32; 3], outward: bool) -> Tri {
    let e1 = sub(t[1], t[0]);
    let e2 = sub(t[2], t[0]);
    let n = cross(e1, e2);
    let c =
        [(t[0][0] + t[1][0] + t[2][0]) / 3.0, (t[0][1] + t[1][1] + t[2][1]) / 3.0, (t[0][2] + t[1][2] + t[2][2]) / 3.0];
    let towards = dot(n, sub(reference, c)) > 0.0;
    if towards != outward { t } else { [t[0], t[2], t[1]] }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The analytic cube (docs/validation.md): the inside of a 2 m cube centred at the origin,
/// Lambertian walls of ρ = 0.5 facing in, an isotropic 100 cd point light at the centre.
/// Each wall is an 8 × 8 grid of quads so lighting meshes start from reasonable elements.
pub fn analytic_cube(dir: &Path) -> Result<()> {
    const N: usize = 8;
    let mut w = GltfWriter::default();
    let walls = w.lambertian("walls rho 0.5", [0.5, 0.5, 0.5], None);
    let mut tris = Vec::new();
    for (axis, side) in [(0usize, -1.0f32), (0, 1.0), (1, -1.0), (1, 1.0), (2, -1.0), (2, 1.0)] {
        let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
        let at = |i: usize, j: usize| {
            let mut p = [0.0f32; 3];
            p[axis] = side;
            p[a] = -1.0 + 2.0 * i as f32 / N as f32;
            p[b] = -1.0 + 2.0 * j as f32 / N as f32;
            p
        };
        for i in 0..N {
            for j in 0..N {
                let (p00, p10, p11, p01) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                tris.push(orient([p00, p10, p11], [0.0; 3], false));
                tris.push(orient([p00, p11, p01], [0.0; 3], false));
            }
        }
    }
    w.mesh("cube walls", &tris, walls);
    w.point_light("isotropic 100 cd", [0.0, 0.0, 0.0], 100.0);
    // Inside: from outside the walls show their backs, which a one-sided mesh leaves black.
    w.camera("inside", [0.3, -0.2, 0.9], yaw_then_pitch(15.0, 10.0), 1.4);
    w.write(dir, "analytic-cube", GENERATOR)
}

/// Latitude–longitude patch of the unit sphere: polar angle θ from +y over [0, θ_max] in
/// `n_theta` steps, azimuth φ (x = sin θ cos φ, z = sin θ sin φ) over [φ0, φ1] in `n_phi`
/// steps; normals face the centre.
pub(crate) fn sphere_patch(theta_max: f32, phi: (f32, f32), n_theta: usize, n_phi: usize) -> Vec<Tri> {
    let at = |i: usize, j: usize| {
        let t = theta_max * i as f32 / n_theta as f32;
        let p = phi.0 + (phi.1 - phi.0) * j as f32 / n_phi as f32;
        snap([t.sin() * p.cos(), t.cos(), t.sin() * p.sin()])
    };
    let mut tris = Vec::new();
    for i in 0..n_theta {
        for j in 0..n_phi {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            // At the poles one of the two is degenerate; it is dropped below.
            tris.push(orient([a, b, c], [0.0; 3], false));
            tris.push(orient([a, c, d], [0.0; 3], false));
        }
    }
    tris.retain(|t| {
        let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
        dot(n, n) > 1e-12
    });
    tris
}

/// Rounds f32 trigonometry's near-zeros (cos π/2 = −4 · 10⁻⁸) to zero, so rims lie exactly
/// in the mirror planes that close them.
fn snap(p: [f32; 3]) -> [f32; 3] {
    p.map(|v| if v.abs() < 1e-6 { 0.0 } else { v })
}

/// A fan from the origin over `arc` (consecutive points), normals facing `towards`.
fn fan(arc: &[[f32; 3]], towards: [f32; 3]) -> Vec<Tri> {
    arc.windows(2).map(|w| orient([[0.0; 3], w[0], w[1]], towards, false)).collect()
}

/// Steps in polar angle per quarter turn. Facets of Δ = π/48 sit at most
/// `1 − cos(Δ/2)` = 5 · 10⁻⁴ of R inside the sphere, so the illuminance of a source at the
/// centre (`∝ 1/d²`) and the enclosure's area are off by about 0.1 %, well inside 0.5 %.
const QUARTER: usize = 24;

/// A diffuse sphere, R = 1 m, ρ = 0.5, an isotropic 100 cd light at the centre.
pub fn sphere(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    let m = w.lambertian("sphere rho 0.5", [0.5; 3], None);
    w.mesh("sphere", &sphere_patch(PI, (0.0, 2.0 * PI), 2 * QUARTER, 4 * QUARTER), m);
    w.point_light("isotropic 100 cd", [0.0, 0.0, 0.0], 100.0);
    w.camera("inside", [0.0, 0.0, 0.7], [0.0, 0.0, 0.0, 1.0], 1.4);
    w.write(dir, "sphere", GENERATOR)
}

/// A diffuse hemisphere (y ≥ 0, R = 1 m, ρ = 0.5) closed by a perfect mirror in y = 0, an
/// isotropic 100 cd light 0.3 m above the mirror on the axis.
pub fn mirror_hemisphere(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    let diffuse = w.lambertian("hemisphere rho 0.5", [0.5; 3], None);
    let mirror = w.mirror("mirror", 1.0);
    w.mesh("hemisphere", &sphere_patch(0.5 * PI, (0.0, 2.0 * PI), QUARTER, 4 * QUARTER), diffuse);
    let rim: Vec<[f32; 3]> = (0..=4 * QUARTER)
        .map(|j| {
            let p = 2.0 * PI * j as f32 / (4 * QUARTER) as f32;
            snap([p.cos(), 0.0, p.sin()])
        })
        .collect();
    w.mesh("mirror y=0", &fan(&rim, [0.0, 1.0, 0.0]), mirror);
    w.point_light("isotropic 100 cd", [0.0, 0.3, 0.0], 100.0);
    w.camera("inside", [0.0, 0.6, 0.75], yaw_then_pitch(0.0, -25.0), 1.4);
    w.write(dir, "mirror-hemisphere", GENERATOR)
}

/// A diffuse quarter sphere (x ≥ 0, y ≥ 0, R = 1 m, ρ = 0.5) closed by perfect mirrors in
/// y = 0 and x = 0, an isotropic 100 cd light 0.3 m off both (at (0.3, 0.3, 0)).
pub fn mirror_quarter_sphere(dir: &Path) -> Result<()> {
    let mut w = GltfWriter::default();
    let diffuse = w.lambertian("quarter sphere rho 0.5", [0.5; 3], None);
    let mirror = w.mirror("mirror", 1.0);
    w.mesh("quarter sphere", &sphere_patch(0.5 * PI, (-0.5 * PI, 0.5 * PI), QUARTER, 2 * QUARTER), diffuse);
    let floor_rim: Vec<[f32; 3]> = (0..=2 * QUARTER)
        .map(|j| {
            let p = -0.5 * PI + PI * j as f32 / (2 * QUARTER) as f32;
            snap([p.cos(), 0.0, p.sin()])
        })
        .collect();
    w.mesh("mirror y=0", &fan(&floor_rim, [0.5, 1.0, 0.0]), mirror);
    let wall_rim: Vec<[f32; 3]> = (0..=2 * QUARTER)
        .map(|j| {
            let t = -0.5 * PI + PI * j as f32 / (2 * QUARTER) as f32;
            snap([0.0, t.cos(), t.sin()])
        })
        .collect();
    w.mesh("mirror x=0", &fan(&wall_rim, [1.0, 0.5, 0.0]), mirror);
    w.point_light("isotropic 100 cd", [0.3, 0.3, 0.0], 100.0);
    w.camera("inside", [0.5, 0.4, 0.5], yaw_then_pitch(24.0, -5.0), 1.4);
    w.write(dir, "mirror-quarter-sphere", GENERATOR)
}

/// CIE 1931 2° colour matching functions, by the multi-lobe Gaussian fit of Wyman, Sloan
/// and Shirley, "Simple Analytic Approximations to the CIE XYZ Color Matching Functions",
/// JCGT 2(2), 2013 (their Eq. 2; within the variability of the measured tables).
fn cie_xyz(lambda: f32) -> [f32; 3] {
    let g = |mu: f32, s1: f32, s2: f32| {
        let t = (lambda - mu) / if lambda < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    [
        1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7) - 0.065 * g(501.1, 20.4, 26.2),
        0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
        1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8),
    ]
}

/// Linear sRGB (Rec. 709 primaries, D65) from CIE XYZ.
fn xyz_to_rgb([x, y, z]: [f32; 3]) -> [f32; 3] {
    [3.2406 * x - 1.5372 * y - 0.4986 * z, -0.9689 * x + 1.8758 * y + 0.0415 * z, 0.0557 * x - 0.2040 * y + 1.0570 * z]
}

/// RGB of a spectrum sampled every 4 nm from 400 nm, weighted by `illuminant(λ)`.
fn spectrum_rgb(values: &[f32], illuminant: impl Fn(f32) -> f32) -> [f32; 3] {
    let mut xyz = [0.0f32; 3];
    for (i, v) in values.iter().enumerate() {
        let l = 400.0 + 4.0 * i as f32;
        let c = cie_xyz(l);
        for k in 0..3 {
            xyz[k] += v * illuminant(l) * c[k];
        }
    }
    xyz_to_rgb(xyz)
}

/// Reflectance spectra of the measured Cornell box, 400–700 nm in 4 nm steps (Cornell
/// University Program of Computer Graphics, "Cornell Box Data").
const WHITE: [f32; 76] = [
    0.343, 0.445, 0.551, 0.624, 0.665, 0.687, 0.708, 0.723, 0.715, 0.710, 0.745, 0.758, 0.739, 0.767, 0.777, 0.765,
    0.751, 0.745, 0.748, 0.729, 0.745, 0.757, 0.753, 0.750, 0.746, 0.747, 0.735, 0.732, 0.739, 0.734, 0.725, 0.721,
    0.733, 0.725, 0.732, 0.743, 0.744, 0.748, 0.728, 0.716, 0.733, 0.726, 0.713, 0.740, 0.754, 0.764, 0.752, 0.736,
    0.734, 0.741, 0.740, 0.732, 0.745, 0.755, 0.751, 0.744, 0.731, 0.733, 0.744, 0.731, 0.712, 0.708, 0.729, 0.730,
    0.727, 0.707, 0.703, 0.729, 0.750, 0.760, 0.751, 0.739, 0.724, 0.730, 0.740, 0.737,
];
const GREEN: [f32; 76] = [
    0.092, 0.096, 0.098, 0.097, 0.098, 0.095, 0.095, 0.097, 0.095, 0.094, 0.097, 0.098, 0.096, 0.101, 0.103, 0.104,
    0.107, 0.109, 0.112, 0.115, 0.125, 0.140, 0.160, 0.187, 0.229, 0.285, 0.343, 0.390, 0.435, 0.464, 0.472, 0.476,
    0.481, 0.462, 0.447, 0.441, 0.426, 0.406, 0.373, 0.347, 0.337, 0.314, 0.285, 0.277, 0.266, 0.250, 0.230, 0.207,
    0.186, 0.171, 0.160, 0.148, 0.141, 0.136, 0.130, 0.126, 0.123, 0.121, 0.122, 0.119, 0.114, 0.115, 0.117, 0.117,
    0.118, 0.120, 0.122, 0.128, 0.132, 0.139, 0.144, 0.146, 0.150, 0.152, 0.157, 0.159,
];
const RED: [f32; 76] = [
    0.040, 0.046, 0.048, 0.053, 0.049, 0.050, 0.053, 0.055, 0.057, 0.056, 0.059, 0.057, 0.061, 0.061, 0.060, 0.062,
    0.062, 0.062, 0.061, 0.062, 0.060, 0.059, 0.057, 0.058, 0.058, 0.058, 0.056, 0.055, 0.056, 0.059, 0.057, 0.055,
    0.059, 0.059, 0.058, 0.059, 0.061, 0.061, 0.063, 0.063, 0.067, 0.068, 0.072, 0.080, 0.090, 0.099, 0.124, 0.154,
    0.192, 0.255, 0.287, 0.349, 0.402, 0.443, 0.487, 0.513, 0.558, 0.584, 0.620, 0.606, 0.609, 0.651, 0.612, 0.610,
    0.650, 0.638, 0.627, 0.620, 0.630, 0.628, 0.642, 0.639, 0.657, 0.639, 0.635, 0.642,
];

/// The Cornell light's relative spectrum, linear between 400, 500, 600, 700 nm.
fn cornell_light(lambda: f32) -> f32 {
    let knots = [(400.0, 0.0), (500.0, 8.0), (600.0, 15.6), (700.0, 18.4)];
    let i = knots.iter().rposition(|k| k.0 <= lambda).unwrap_or(0).min(2);
    let ((l0, v0), (l1, v1)) = (knots[i], knots[i + 1]);
    v0 + (v1 - v0) * ((lambda - l0) / (l1 - l0)).clamp(0.0, 1.0)
}

/// Reflectance RGB under the equal-energy illuminant, normalised so ρ(λ) = 1 gives (1, 1, 1).
pub fn reflectance_rgb(spectrum: &[f32; 76]) -> [f32; 3] {
    let rgb = spectrum_rgb(spectrum, |_| 1.0);
    let white = spectrum_rgb(&[1.0; 76], |_| 1.0);
    std::array::from_fn(|k| rgb[k] / white[k])
}

/// The light's colour (unit luminance) from its spectrum.
pub fn cornell_light_colour() -> [f32; 3] {
    let rgb = spectrum_rgb(&[1.0; 76], cornell_light);
    let y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    rgb.map(|c| c.max(0.0) / y)
}

/// Luminance chosen for the Cornell light (cd/m²): 130 mm × 105 mm then emits
/// π · 10⁴ · 0.01365 ≈ 429 lm, about a 40 W incandescent lamp.
pub const CORNELL_LIGHT_LUMINANCE: f32 = 1.0e4;

/// The measured Cornell box (mm → m), its camera, RGB reflectances from the spectra.
pub fn cornell_box(dir: &Path) -> Result<()> {
    let mm = |p: [f32; 3]| p.map(|v| v / 1000.0);
    let centre = mm([278.0, 274.4, 279.6]);
    let mut w = GltfWriter::default();
    let white = w.lambertian("white", reflectance_rgb(&WHITE), None);
    let green = w.lambertian("green", reflectance_rgb(&GREEN), None);
    let red = w.lambertian("red", reflectance_rgb(&RED), None);
    let light = w.emitter("light", [0.78; 3], cornell_light_colour(), CORNELL_LIGHT_LUMINANCE);
    let quad = |c: [[f32; 3]; 4], towards: [f32; 3], outward: bool| -> Vec<Tri> {
        let c = c.map(mm);
        vec![orient([c[0], c[1], c[2]], towards, outward), orient([c[0], c[2], c[3]], towards, outward)]
    };
    let walls = [
        ("floor", white, [[552.8, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 559.2], [549.6, 0.0, 559.2]]),
        ("ceiling", white, [[556.0, 548.8, 0.0], [556.0, 548.8, 559.2], [0.0, 548.8, 559.2], [0.0, 548.8, 0.0]]),
        ("back wall", white, [[549.6, 0.0, 559.2], [0.0, 0.0, 559.2], [0.0, 548.8, 559.2], [556.0, 548.8, 559.2]]),
        ("right wall", green, [[0.0, 0.0, 559.2], [0.0, 0.0, 0.0], [0.0, 548.8, 0.0], [0.0, 548.8, 559.2]]),
        ("left wall", red, [[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2], [556.0, 548.8, 0.0]]),
    ];
    for (name, material, corners) in walls {
        w.mesh(name, &quad(corners, centre, false), material);
    }
    // The light sits a hair below the ceiling so the two never overlap.
    let light_y = 548.8 - 0.1;
    w.mesh(
        "light",
        &quad(
            [[343.0, light_y, 227.0], [343.0, light_y, 332.0], [213.0, light_y, 332.0], [213.0, light_y, 227.0]],
            [278.0 / 1000.0, 0.0, 279.6 / 1000.0],
            false,
        ),
        light,
    );
    for (name, top, height) in [
        ("short block", [[130.0, 65.0], [82.0, 225.0], [240.0, 272.0], [290.0, 114.0]], 165.0f32),
        ("tall block", [[423.0, 247.0], [265.0, 296.0], [314.0, 456.0], [472.0, 406.0]], 330.0),
    ] {
        let mid =
            [top.iter().map(|p| p[0]).sum::<f32>() / 4.0, height / 2.0, top.iter().map(|p| p[1]).sum::<f32>() / 4.0];
        let mid = mm(mid);
        let mut tris = quad(top.map(|p| [p[0], height, p[1]]), mid, true);
        for k in 0..4 {
            let (a, b) = (top[k], top[(k + 1) % 4]);
            tris.extend(quad(
                [[a[0], height, a[1]], [b[0], height, b[1]], [b[0], 0.0, b[1]], [a[0], 0.0, a[1]]],
                mid,
                true,
            ));
        }
        w.mesh(name, &tris, white);
    }
    // 35 mm lens on 25 mm film: yfov = 2 atan(12.5 / 35). The camera looks along +z: a
    // half turn about y maps the node's −z onto +z.
    w.camera("camera", mm([278.0, 273.0, -800.0]), [0.0, 1.0, 0.0, 0.0], 2.0 * (12.5f32 / 35.0).atan());
    w.write(dir, "cornell-box", GENERATOR)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_colour_matching_fit_peaks_where_the_cie_tables_do() {
        let peak =
            |k: usize| (380i32..780).max_by(|&a, &b| cie_xyz(a as f32)[k].total_cmp(&cie_xyz(b as f32)[k])).unwrap();
        // CIE 1931: x̄ peaks at 599 nm (1.062), ȳ at 555 nm (1.000), z̄ at 446 nm (1.782).
        assert!((peak(0) - 599).abs() <= 3 && (peak(1) - 556).abs() <= 4 && (peak(2) - 446).abs() <= 4);
        assert!((cie_xyz(555.0)[1] - 1.0).abs() < 0.02);
    }

    #[test]
    fn cornell_reflectances_have_the_expected_hues() {
        let (w, g, r) = (reflectance_rgb(&WHITE), reflectance_rgb(&GREEN), reflectance_rgb(&RED));
        assert!(w.iter().all(|&c| (0.6..0.8).contains(&c)), "{w:?}");
        assert!(g[1] > g[0] && g[1] > g[2], "{g:?}");
        assert!(r[0] > r[1] && r[0] > r[2], "{r:?}");
        let light = cornell_light_colour();
        assert!(light[0] > light[2], "the light is warm: {light:?}");
    }
}

#[cfg(test)]
mod enclosure_tests {
    use glam::Vec3;
    use jnd_scene::{Light, Ray, Scene};
    use rand::{RngExt, SeedableRng};

    /// No ray from the light escapes a closed scene, and the sphere's vertices are on R = 1.
    #[test]
    fn the_analytic_enclosures_are_closed() {
        let dir = tempfile::tempdir().unwrap();
        super::write_all(dir.path()).unwrap();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(17);
        // The Cornell box is open at the front by design, so it is not among them.
        for name in ["analytic-cube", "sphere", "mirror-hemisphere", "mirror-quarter-sphere"] {
            let scene = Scene::load(&dir.path().join(format!("{name}.gltf"))).unwrap();
            let Light::Point { position: from, .. } = scene.lights()[0] else { panic!("{name} has a point light") };
            for _ in 0..20_000 {
                let d =
                    Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                if d.length() < 1e-3 {
                    continue;
                }
                assert!(
                    scene.bvh().closest_hit(&Ray::new(from, d.normalize())).is_some(),
                    "{name}: a ray escapes along {d}"
                );
            }
            if name == "sphere" {
                for t in scene.triangles() {
                    assert!(t.vertices.iter().all(|v| (v.length() - 1.0).abs() < 1e-6));
                    assert!(t.geometric_normal().dot(t.vertices[0]) < 0.0, "normals face the centre");
                }
            }
        }
    }
}
