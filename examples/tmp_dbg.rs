use bvh2gltf::body::{components, obj, orient, slice};
use bvh2gltf::space::Frame;
fn main() {
    let path = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let mesh = obj::read(&path).unwrap();
    let comps = components::find_components(&mesh);
    let tris: Vec<[u32; 3]> = mesh.triangles.iter().filter(|t| comps.of_vertex[t[0] as usize] == 0).copied().collect();
    let pts: Vec<glam::Vec3> = mesh.positions.iter().zip(&comps.of_vertex).filter(|(_, c)| **c == 0).map(|(p, _)| *p).collect();
    let s = orient::Surface { positions: &mesh.positions, weld: &comps.weld, triangles: &tris };
    let o = orient::orient(&s, &pts, Default::default()).unwrap();
    let f = Frame::new(o.up, o.front, o.units, &pts);
    let scene: Vec<glam::Vec3> = mesh.positions.iter().map(|p| f.scene_from_file(*p)).collect();
    let h = o.height_file_units * o.units.metres();
    let ys: Vec<f32> = (0..60).map(|k| h * (0.30 + k as f32 * 0.01)).collect();
    for sec in slice::horizontal(&scene, &comps.weld, &tris, &ys) {
        let cs: Vec<String> = sec.contours.iter().take(4).map(|c| format!("[{:.3}..{:.3} g{:.2}]", c.min.x, c.max.x, c.girth)).collect();
        println!("{:.3} ({:.2}H): {}", sec.plane.origin.y, sec.plane.origin.y / h, cs.join(" "));
    }
}
