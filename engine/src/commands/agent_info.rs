use vxn_agents::{Architecture, ModelConfig, ParameterCounts, Preset};
use vxn_components::Task;

/// The paper's reported sizes (§5): VIENNA-MT and four single-task models.
const PAPER_MULTITASK_PARAMETERS: &str = "31 M";
const PAPER_FOUR_SINGLE_TASK_PARAMETERS: &str = "101 M";

/// Prints the parameter counts of VIENNA and Seq2Seq under a preset: per module of the multitask
/// model, and the multitask model against four single-task models, beside the paper's figures.
pub fn agent_info(preset: Preset) -> anyhow::Result<()> {
    for architecture in Architecture::ALL {
        let config = ModelConfig::preset(architecture, preset);
        let multitask = config.parameter_counts()?;
        let single_task_total = Task::ALL
            .into_iter()
            .map(|task| {
                config
                    .single_task(task)
                    .parameter_counts()
                    .map(|counts| counts.total())
            })
            .sum::<Result<usize, _>>()?;
        println!("{} ({preset})", architecture.paper_name());
        print_modules(&multitask);
        println!(
            "  {:<44} {:>14}",
            "multitask (MT), total",
            thousands(multitask.total())
        );
        println!(
            "  {:<44} {:>14}",
            "4 single-task models (4 × ST), total",
            thousands(single_task_total)
        );
        if (architecture, preset) == (Architecture::Vienna, Preset::Paper) {
            println!(
                "  paper: MT {PAPER_MULTITASK_PARAMETERS}, 4 × ST {PAPER_FOUR_SINGLE_TASK_PARAMETERS}"
            );
        }
        println!();
    }
    Ok(())
}

fn print_modules(counts: &ParameterCounts) {
    for (module, count) in counts.grouped(1) {
        println!("  {module:<44} {:>14}", thousands(count));
    }
}

/// `1234567` as `1,234,567`.
fn thousands(value: usize) -> String {
    let digits = value.to_string();
    let mut grouped = String::new();
    for (index, digit) in digits.chars().enumerate() {
        if index > 0 && (digits.len() - index).is_multiple_of(3) {
            grouped.push(',');
        }
        grouped.push(digit);
    }
    grouped
}

#[cfg(test)]
mod tests {
    #[test]
    fn thousands_are_separated() {
        assert_eq!(super::thousands(7), "7");
        assert_eq!(super::thousands(1234), "1,234");
        assert_eq!(super::thousands(86_166_721), "86,166,721");
    }
}
