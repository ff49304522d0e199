use std::path::Path;

use anyhow::Context;
use vxn_components::SceneSplit;
use vxn_systems::scene::{SceneLibrary, SceneSource, write_glb};

use crate::output::write_atomically;
use crate::scenario::ScenarioFile;

/// Writes the scenario's procedural houses as binary glTF, `output/{scene name}.glb` each (in
/// the vxn convention of [`write_glb`]), and prints one line per file: its path, triangles and
/// bytes. `split` keeps the houses of one split; `scenes` keeps the first that many houses of
/// each split exported.
pub fn scene_export(
    source: &ScenarioFile,
    output: &Path,
    split: Option<SceneSplit>,
    scenes: Option<usize>,
) -> anyhow::Result<()> {
    let scenario = source.load()?;
    if scenes == Some(0) {
        anyhow::bail!("--scenes must be at least 1");
    }
    if let Some(files) = &scenario.world.scene_files {
        anyhow::bail!(
            "{}: scene export writes generated houses, and this world's scenes are read from \
             files under {} already (world.scene_files)",
            source.path.display(),
            files.directory.display()
        );
    }
    let splits = match split {
        Some(split) => vec![split],
        None => vec![SceneSplit::Train, SceneSplit::ValUnseen],
    };
    // Only the houses exported are generated: each house's seed depends on its split and index,
    // not on the others.
    let sources: Vec<_> = splits
        .iter()
        .flat_map(|&split| {
            SceneLibrary::procedural_sources(&scenario.world, scenario.seed)
                .into_iter()
                .filter(move |house| house.split == split)
                .take(scenes.unwrap_or(usize::MAX))
        })
        .map(|house| Box::new(house) as Box<dyn SceneSource>)
        .collect();
    if sources.is_empty() {
        anyhow::bail!("the scenario has no houses in the split asked for");
    }
    let library = SceneLibrary::load(&sources)?;
    for scene in &library.scenes {
        let glb = write_glb(scene).with_context(|| format!("exporting {}", scene.name))?;
        let path = output.join(format!("{}.glb", scene.name));
        write_atomically(&path, &glb).with_context(|| format!("writing {}", path.display()))?;
        println!(
            "{}  {} triangles  {} bytes",
            path.display(),
            scene.mesh.triangles.len(),
            glb.len()
        );
    }
    Ok(())
}
