use std::fmt::Write;

use vxn_components::{ObjectCategory, RoomType, Scene, SceneSplit, Split};
use vxn_systems::scene::LayoutFamily;

use crate::episode_sets::sample_episode_set;
use crate::scenario::{Scenario, ScenarioFile};
use crate::world_data::WorldData;

/// Prints the statistics of a scenario's houses (per scene split: floor area, rooms, room types,
/// layout families, doors, objects per category) and of `episodes` sampled episodes per task and
/// split the scenario runs (geodesic distance and its ratio to the straight-line distance).
pub fn scene_stats(source: &ScenarioFile, episodes: u32) -> anyhow::Result<()> {
    let scenario = source.load()?;
    if episodes == 0 {
        anyhow::bail!("--episodes must be at least 1");
    }
    let world = WorldData::build(&scenario)?;
    let generated = scenario.world.scene_files.is_none();
    print!("{}", scene_report(&world.scenes.scenes, generated));
    print!("{}", episode_report(&scenario, &world, episodes)?);
    Ok(())
}

/// The mean, least, greatest and 10th, 50th and 90th percentiles of some values (nearest rank:
/// the value at index round(q · (n − 1)) of the sorted values).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub mean: f64,
    pub min: f64,
    pub p10: f64,
    pub p50: f64,
    pub p90: f64,
    pub max: f64,
}

impl Summary {
    /// The summary of `values`; `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank = |quantile: f64| sorted[(quantile * (sorted.len() - 1) as f64).round() as usize];
        Some(Summary {
            mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
            min: sorted[0],
            p10: rank(0.1),
            p50: rank(0.5),
            p90: rank(0.9),
            max: sorted[sorted.len() - 1],
        })
    }
}

/// One line: the key, then the summary of `values` with two decimals.
fn summary_line(report: &mut String, key: &str, values: &[f64]) {
    let Some(summary) = Summary::of(values) else {
        let _ = writeln!(report, "  {key:<16} none");
        return;
    };
    let _ = writeln!(
        report,
        "  {key:<16} mean {:.2}  min {:.2}  p10 {:.2}  p50 {:.2}  p90 {:.2}  max {:.2}",
        summary.mean, summary.min, summary.p10, summary.p50, summary.p90, summary.max
    );
}

/// One line: the key, then `name count` for each entry.
fn count_line<'a>(report: &mut String, key: &str, counts: impl Iterator<Item = (&'a str, usize)>) {
    let entries: Vec<String> = counts
        .map(|(name, count)| format!("{name} {count}"))
        .collect();
    let _ = writeln!(report, "  {key:<16} {}", entries.join("  "));
}

/// The houses' statistics per scene split: `floor_area_m2` (the rooms' floors), `rooms`,
/// `doors`, then the number of rooms of each type, of houses of each layout family (by seed,
/// when the scenes are `generated` houses rather than files) and of objects of each category.
pub fn scene_report(scenes: &[Scene], generated: bool) -> String {
    let mut report = String::new();
    for (split, name) in [
        (SceneSplit::Train, "train"),
        (SceneSplit::ValUnseen, "val_unseen"),
    ] {
        let houses: Vec<&Scene> = scenes.iter().filter(|scene| scene.split == split).collect();
        let _ = writeln!(report, "scenes {name}: {} houses", houses.len());
        let per_house = |value: &dyn Fn(&Scene) -> f64| -> Vec<f64> {
            houses.iter().map(|scene| value(scene)).collect()
        };
        summary_line(
            &mut report,
            "floor_area_m2",
            &per_house(&|scene| {
                scene
                    .rooms
                    .iter()
                    .map(|room| f64::from(room.bounds.area()))
                    .sum()
            }),
        );
        summary_line(
            &mut report,
            "rooms",
            &per_house(&|scene| scene.rooms.len() as f64),
        );
        summary_line(
            &mut report,
            "doors",
            &per_house(&|scene| scene.doors.len() as f64),
        );
        let rooms_of = |room_type: RoomType| {
            houses
                .iter()
                .flat_map(|scene| &scene.rooms)
                .filter(|room| room.room_type == room_type)
                .count()
        };
        count_line(
            &mut report,
            "room_types",
            RoomType::ALL
                .into_iter()
                .map(|room_type| (room_type.name(), rooms_of(room_type))),
        );
        if generated {
            count_line(
                &mut report,
                "layout_families",
                LayoutFamily::ALL.into_iter().map(|family| {
                    let count = houses
                        .iter()
                        .filter(|scene| LayoutFamily::of_seed(scene.seed) == family)
                        .count();
                    (family.name(), count)
                }),
            );
        }
        count_line(
            &mut report,
            "objects",
            ObjectCategory::ALL.into_iter().map(|category| {
                let count = houses
                    .iter()
                    .map(|scene| scene.objects_of(category).count())
                    .sum();
                (category.name(), count)
            }),
        );
    }
    report
}

/// For each evaluation split (not `train`) and task the scenario runs, `episodes` episodes
/// sampled as evaluation samples them: `geodesic_m` and `geodesic_ratio` (geodesic over
/// straight-line distance, for episodes whose straight-line distance is positive).
fn episode_report(scenario: &Scenario, world: &WorldData, episodes: u32) -> anyhow::Result<String> {
    let mut report = String::new();
    let splits: Vec<Split> = scenario
        .run
        .splits
        .iter()
        .copied()
        .filter(|&split| split != Split::Train)
        .collect();
    for split in splits {
        for &task in &scenario.run.tasks {
            let set = sample_episode_set(scenario, world, task, split, episodes)?;
            let geodesic: Vec<f64> = set
                .iter()
                .map(|sampled| f64::from(sampled.episode.geodesic_distance))
                .collect();
            let ratio: Vec<f64> = set
                .iter()
                .filter(|sampled| sampled.episode.euclidean_distance > 0.0)
                .map(|sampled| {
                    f64::from(sampled.episode.geodesic_distance)
                        / f64::from(sampled.episode.euclidean_distance)
                })
                .collect();
            let _ = writeln!(
                report,
                "episodes {} {}: {} episodes",
                split.name(),
                task.name(),
                set.len()
            );
            summary_line(&mut report, "geodesic_m", &geodesic);
            summary_line(&mut report, "geodesic_ratio", &ratio);
        }
    }
    Ok(report)
}
