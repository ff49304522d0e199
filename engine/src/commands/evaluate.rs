//! `evaluate SPEC`: several agents on the same evaluation episodes, tabulated as the paper's
//! Table 3 (one table per task: SR, NE, OR and SPL on each split, nDTW and SDTW for VLN).

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError, Split, Task};
use vxn_systems::metrics::TaskSplitResult;

use super::run::{RunReport, evaluate as evaluate_scenario};
use crate::curves::{BarPanel, BarSeries, draw_bar_panels};
use crate::output::write_atomically;
use crate::policy_choice::PolicyChoice;
use crate::scenario::{ScenarioFile, parse_toml, read_config_text};

/// An evaluation: the scenario whose episodes every agent runs, and the agents. Paths are
/// relative to the working directory, as in scenarios.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluationSpec {
    /// The scenario: its world, evaluation episodes, tasks and splits.
    pub scenario: PathBuf,
    /// Where to write (default: `runs/` and the spec file's name).
    pub output: Option<PathBuf>,
    /// The tasks evaluated (default: the scenario's `run.tasks`).
    pub tasks: Option<Vec<Task>>,
    /// The splits evaluated (default: the scenario's `run.splits`).
    pub splits: Option<Vec<Split>>,
    /// The agents, in the tables' order.
    pub agents: Vec<AgentEntry>,
}

/// One agent of an evaluation.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentEntry {
    /// Its row's name in the tables.
    pub name: String,
    /// The policy, as `run --policy` takes it: `random`, `oracle`, `checkpoint:PATH[,PATH...]`
    /// (single-task models, one per task), or an untrained `vienna:PRESET` / `seq2seq:PRESET`.
    pub policy: PolicyChoice,
    /// The agent's own scenario, for an agent trained with other sensors (an ablation): it must
    /// give the same episodes as the evaluation's scenario.
    pub scenario: Option<PathBuf>,
}

impl EvaluationSpec {
    /// Reads and checks an evaluation spec; errors name the file, the line and the key.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        parse_toml(&read_config_text(path)?, path, Self::validate)
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.require("agents", !self.agents.is_empty(), "at least one [[agents]]");
        let mut names = HashSet::new();
        for agent in &self.agents {
            checks.require(
                "agents",
                !agent.name.trim().is_empty() && names.insert(agent.name.trim()),
                "agents with distinct, non-empty names",
            );
        }
        if let Some(tasks) = &self.tasks {
            checks.require("tasks", !tasks.is_empty(), "at least one task");
        }
        if let Some(splits) = &self.splits {
            checks.require("splits", !splits.is_empty(), "at least one split");
        }
        checks.finish()
    }
}

/// What `evaluate` measured of one agent.
#[derive(Debug, Serialize)]
pub struct AgentResult {
    pub name: String,
    pub policy: String,
    /// Parameters of its networks (none for a built-in policy).
    pub parameters: Option<usize>,
    /// Where its run's report, recording and maps are.
    pub output: PathBuf,
    pub results: Vec<TaskSplitResult>,
}

/// `report.json` of `evaluate`: every agent's results on the same episodes.
#[derive(Debug, Serialize)]
pub struct EvaluationReport {
    pub spec: PathBuf,
    pub scenario: String,
    pub seed: u64,
    pub tasks: Vec<Task>,
    pub splits: Vec<Split>,
    /// The digest of the episodes every agent ran (see [`RunReport::episodes_digest`]).
    pub episodes_digest: String,
    pub agents: Vec<AgentResult>,
}

/// Evaluates every agent of the spec at `spec_path` on the same episodes and writes, into the
/// output directory (`output`, else the spec's, else `runs/NAME`): each agent's run under
/// `agents/`, and `table.md`, `table.csv`, `table.png` and `report.json`. An agent whose
/// scenario gives other episodes stops the evaluation before any table is written.
pub fn evaluate(spec_path: &Path, output: Option<PathBuf>) -> anyhow::Result<EvaluationReport> {
    let spec = EvaluationSpec::load(spec_path)?;
    let base = ScenarioFile::new(&spec.scenario).load()?;
    let tasks = spec.tasks.clone().unwrap_or_else(|| base.run.tasks.clone());
    let splits = spec
        .splits
        .clone()
        .unwrap_or_else(|| base.run.splits.clone());
    let output = output.or(spec.output.clone()).unwrap_or_else(|| {
        let name = spec_path.file_stem().unwrap_or_default();
        Path::new("runs").join(name)
    });
    let mut agents = Vec::new();
    let mut digest: Option<(String, String)> = None;
    for (index, agent) in spec.agents.iter().enumerate() {
        let mut scenario = match &agent.scenario {
            Some(path) => ScenarioFile::new(path).load()?,
            None => base.clone(),
        };
        scenario.run.policy = agent.policy.clone();
        scenario.run.tasks = tasks.clone();
        scenario.run.splits = splits.clone();
        let parameters = agent
            .policy
            .parameter_count()
            .with_context(|| format!("the agent {:?}", agent.name))?;
        let directory = output
            .join("agents")
            .join(format!("{index:02}-{}", file_name_part(&agent.name)));
        eprintln!("evaluating {} ({})", agent.name, agent.policy);
        let report = evaluate_scenario(&scenario, &directory)
            .with_context(|| format!("evaluating the agent {:?}", agent.name))?;
        check_same_episodes(&mut digest, agent, &report, &spec)?;
        agents.push(AgentResult {
            name: agent.name.clone(),
            policy: agent.policy.to_string(),
            parameters,
            output: directory,
            results: report.results,
        });
    }
    let report = EvaluationReport {
        spec: spec_path.to_path_buf(),
        scenario: base.name.clone(),
        seed: base.seed,
        tasks,
        splits,
        episodes_digest: digest.map(|(digest, _)| digest).unwrap_or_default(),
        agents,
    };
    write_tables(&report, &output)?;
    println!("{}", markdown_tables(&report));
    println!("wrote {}", output.display());
    Ok(report)
}

/// Fails unless `report`'s episodes are those of the first agent (`first`: its digest and name).
fn check_same_episodes(
    first: &mut Option<(String, String)>,
    agent: &AgentEntry,
    report: &RunReport,
    spec: &EvaluationSpec,
) -> anyhow::Result<()> {
    match first {
        None => *first = Some((report.episodes_digest.clone(), agent.name.clone())),
        Some((digest, name)) if *digest != report.episodes_digest => anyhow::bail!(
            "the agent {:?} ran other episodes than {name:?} (digest {} against {digest}): its \
             scenario {} must match {} in everything but its sensors and policy",
            agent.name,
            report.episodes_digest,
            agent
                .scenario
                .as_deref()
                .unwrap_or(&spec.scenario)
                .display(),
            spec.scenario.display()
        ),
        Some(_) => {}
    }
    Ok(())
}

/// `name` with every character but ASCII letters, digits and `-` replaced by `_`, for a
/// directory name.
fn file_name_part(name: &str) -> String {
    name.chars()
        .map(|character| {
            if character.is_ascii_alphanumeric() || character == '-' {
                character
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes `table.md`, `table.csv`, `table.png` and `report.json` into `output`.
fn write_tables(report: &EvaluationReport, output: &Path) -> anyhow::Result<()> {
    let write = |name: &str, text: String| {
        let path = output.join(name);
        write_atomically(&path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))
    };
    write("table.md", markdown_tables(report))?;
    write("table.csv", csv_table(report))?;
    draw_bar_panels(&success_rate_panels(report), 2, &output.join("table.png"))?;
    write("report.json", serde_json::to_string_pretty(report)? + "\n")
}

/// The result of `agent` on `task` and `split`, if it was evaluated there.
fn result_of(agent: &AgentResult, task: Task, split: Split) -> Option<&TaskSplitResult> {
    agent
        .results
        .iter()
        .find(|result| result.task == task && result.split == split)
}

/// A column of one split in a task's table: its name, its value in a result (`None` where it
/// does not apply) and whether it is printed as a percentage.
struct Column {
    name: &'static str,
    value: fn(&TaskSplitResult) -> Option<f64>,
    percent: bool,
}

/// Every column, in the tables' order: the paper's SR, NE, OR and SPL, then nDTW and SDTW, which
/// only VLN has.
const COLUMNS: [Column; 6] = [
    Column {
        name: "SR",
        value: |result| Some(result.success_rate),
        percent: true,
    },
    Column {
        name: "NE",
        value: |result| Some(result.navigation_error),
        percent: false,
    },
    Column {
        name: "OR",
        value: |result| Some(result.oracle_success_rate),
        percent: true,
    },
    Column {
        name: "SPL",
        value: |result| Some(result.spl),
        percent: true,
    },
    Column {
        name: "nDTW",
        value: |result| result.ndtw,
        percent: true,
    },
    Column {
        name: "SDTW",
        value: |result| result.sdtw,
        percent: true,
    },
];

/// The columns of one split in a task's table: all of them for VLN, the paper's four otherwise.
fn split_columns(task: Task) -> &'static [Column] {
    if task == Task::Vln {
        &COLUMNS
    } else {
        &COLUMNS[..4]
    }
}

/// The value of `column` in a result, formatted as the paper prints it (rates as percentages,
/// NE in metres), or `-` where there is none.
fn cell(result: Option<&TaskSplitResult>, column: &Column) -> String {
    match result.and_then(column.value) {
        None => "-".into(),
        Some(value) if column.percent => format!("{:.1}", 100.0 * value),
        Some(value) => format!("{value:.2}"),
    }
}

/// An agent's parameter count in millions, or `-` for a built-in policy.
fn parameters_cell(agent: &AgentResult) -> String {
    agent
        .parameters
        .map_or("-".into(), |count| format!("{:.2} M", count as f64 / 1e6))
}

/// One Markdown table per task, as the paper's Table 3 has: a row per agent, and per split the
/// task's columns.
fn markdown_tables(report: &EvaluationReport) -> String {
    let mut text = format!(
        "# {} (seed {}, episodes {})\n",
        report.scenario, report.seed, report.episodes_digest
    );
    for &task in &report.tasks {
        let columns = split_columns(task);
        let _ = writeln!(text, "\n## {}\n", task.name());
        let mut header = "| Agent | Params |".to_string();
        let mut rule = "| --- | ---: |".to_string();
        for split in &report.splits {
            for column in columns {
                let _ = write!(header, " {} {} |", split.name(), column.name);
                rule.push_str(" ---: |");
            }
        }
        let _ = writeln!(text, "{header}\n{rule}");
        for agent in &report.agents {
            let mut row = format!("| {} | {} |", agent.name, parameters_cell(agent));
            for &split in &report.splits {
                for column in columns {
                    let _ = write!(row, " {} |", cell(result_of(agent, task, split), column));
                }
            }
            let _ = writeln!(text, "{row}");
        }
    }
    text
}

/// The tables as CSV: a row per agent and task (as a row of one of the paper's sub-tables),
/// with every split's SR, NE, OR, SPL, nDTW and SDTW (empty where a value does not apply).
fn csv_table(report: &EvaluationReport) -> String {
    let columns = split_columns(Task::Vln);
    let mut text = "agent,policy,parameters,task".to_string();
    for split in &report.splits {
        for column in columns {
            let _ = write!(text, ",{}_{}", split.name(), column.name);
        }
    }
    text.push('\n');
    for agent in &report.agents {
        for &task in &report.tasks {
            let _ = write!(
                text,
                "{},{},{},{}",
                csv_field(&agent.name),
                csv_field(&agent.policy),
                agent
                    .parameters
                    .map_or(String::new(), |count| count.to_string()),
                task.name()
            );
            for &split in &report.splits {
                for column in columns {
                    let value = cell(result_of(agent, task, split), column);
                    let _ = write!(text, ",{}", if value == "-" { "" } else { &value });
                }
            }
            text.push('\n');
        }
    }
    text
}

/// `field` quoted for CSV when it holds a comma, a quote or a line break.
fn csv_field(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

/// A bar panel per split: each task's SR (%) for every agent.
fn success_rate_panels(report: &EvaluationReport) -> Vec<BarPanel> {
    report
        .splits
        .iter()
        .map(|&split| BarPanel {
            title: format!("SR on {}", split.name()),
            y_label: "SR (%)".into(),
            groups: report.tasks.iter().map(|task| task.name().into()).collect(),
            series: report
                .agents
                .iter()
                .map(|agent| BarSeries {
                    name: agent.name.clone(),
                    values: report
                        .tasks
                        .iter()
                        .map(|&task| {
                            result_of(agent, task, split)
                                .map_or(f64::NAN, |result| 100.0 * result.success_rate)
                        })
                        .collect(),
                })
                .collect(),
        })
        .collect()
}
