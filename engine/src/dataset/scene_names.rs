use std::collections::HashMap;

use vxn_components::SceneId;

/// The `scene_id` strings episode files give scenes, indexed by [`SceneId`]: writing turns ids
/// into names, reading turns names back into ids.
///
/// A name may be a plain scene name (`house_train_003`) or a path (`vxn/house_train_003.glb`);
/// the keys of ObjectNav's `goals_by_category` use its basename (the part after the last `/`),
/// as Habitat does. Habitat's own files name scenes by longer paths
/// (`data/scene_datasets/mp3d/17DRP5sb8fy/17DRP5sb8fy.glb`), which [`SceneNames::find`] resolves
/// by their tail.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneNames {
    names: Vec<String>,
    ids_by_name: HashMap<String, SceneId>,
    ids_by_basename: HashMap<String, SceneId>,
}

impl SceneNames {
    /// Scene `i` is called `names[i]`. Panics when two scenes share a name, which the scene
    /// library never produces.
    pub fn new(names: Vec<String>) -> Self {
        let mut ids_by_name = HashMap::with_capacity(names.len());
        let mut ids_by_basename = HashMap::with_capacity(names.len());
        for (index, name) in names.iter().enumerate() {
            let id = SceneId::try_from(index).expect("more scenes than scene ids");
            let previous = ids_by_name.insert(name.clone(), id);
            assert!(previous.is_none(), "two scenes are called `{name}`");
            ids_by_basename
                .entry(scene_basename(name).to_owned())
                .or_insert(id);
        }
        Self {
            names,
            ids_by_name,
            ids_by_basename,
        }
    }

    /// The name of scene `id`, if there is such a scene.
    pub fn name(&self, id: SceneId) -> Option<&str> {
        self.names.get(id as usize).map(String::as_str)
    }

    /// The scene called `name`, if any.
    pub fn id(&self, name: &str) -> Option<SceneId> {
        self.ids_by_name.get(name).copied()
    }

    /// The scene a `scene_id` of an episode file names: the scene called exactly that, or else
    /// the one scene whose name is a tail of it made of whole path components (scene
    /// `17DRP5sb8fy/17DRP5sb8fy.glb` for `data/scene_datasets/mp3d/17DRP5sb8fy/17DRP5sb8fy.glb`).
    pub fn find(&self, scene_id: &str) -> Result<SceneId, SceneNotFound> {
        if let Some(id) = self.id(scene_id) {
            return Ok(id);
        }
        let matches: Vec<&str> = self
            .names
            .iter()
            .map(String::as_str)
            .filter(|name| {
                scene_id
                    .strip_suffix(name)
                    .is_some_and(|head| head.ends_with('/'))
            })
            .collect();
        match matches.as_slice() {
            [] => Err(SceneNotFound::Unknown),
            [name] => Ok(self.ids_by_name[*name]),
            _ => Err(SceneNotFound::Ambiguous(
                matches.into_iter().map(str::to_owned).collect(),
            )),
        }
    }

    /// The first scene whose name has this basename, if any.
    pub fn id_by_basename(&self, basename: &str) -> Option<SceneId> {
        self.ids_by_basename.get(basename).copied()
    }
}

/// Why [`SceneNames::find`] found no scene.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneNotFound {
    /// No scene has that name, or a name that ends it.
    Unknown,
    /// Several scenes have names that end it: these.
    Ambiguous(Vec<String>),
}

/// The part of a scene name after its last `/`, as Python's `os.path.basename` gives it.
pub fn scene_basename(name: &str) -> &str {
    name.rsplit('/').next().unwrap_or(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn habitat_paths_resolve_by_their_tail_of_whole_components() {
        let scenes = SceneNames::new(vec![
            "train/two_rooms.glb".to_owned(),
            "val_unseen/two_rooms.glb".to_owned(),
            "17DRP5sb8fy/17DRP5sb8fy.glb".to_owned(),
        ]);
        assert_eq!(scenes.find("val_unseen/two_rooms.glb"), Ok(1));
        assert_eq!(
            scenes.find("data/scene_datasets/mp3d/17DRP5sb8fy/17DRP5sb8fy.glb"),
            Ok(2)
        );
        assert_eq!(scenes.find("data/train/two_rooms.glb"), Ok(0));
        // A tail must start at a `/`: `xval_unseen/...` does not end in `/val_unseen/...`.
        assert_eq!(
            scenes.find("data/xval_unseen/two_rooms.glb"),
            Err(SceneNotFound::Unknown)
        );
        assert_eq!(
            scenes.find("two_rooms.glb"),
            Err(SceneNotFound::Unknown),
            "a name shorter than the scene names matches none"
        );
        let flat = SceneNames::new(vec![
            "a/two_rooms.glb".to_owned(),
            "two_rooms.glb".to_owned(),
        ]);
        assert_eq!(
            flat.find("mp3d/a/two_rooms.glb"),
            Err(SceneNotFound::Ambiguous(vec![
                "a/two_rooms.glb".to_owned(),
                "two_rooms.glb".to_owned()
            ]))
        );
        assert_eq!(flat.find("two_rooms.glb"), Ok(1));
    }
}
