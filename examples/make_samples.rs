//! Writes the generated files of `samples/`: `cargo run --example make_samples`.

use std::path::Path;

fn main() -> std::io::Result<()> {
    let samples = Path::new(env!("CARGO_MANIFEST_DIR")).join("samples");
    std::fs::write(samples.join("dance.bvh"), bvh2gltf::synth::dance::sample())?;
    println!("wrote {}", samples.join("dance.bvh").display());
    Ok(())
}
