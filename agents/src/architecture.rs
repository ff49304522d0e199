//! Which network a model is ([`Architecture`]) and at which size a preset builds it
//! ([`Preset`]), by the names scenarios, command lines and checkpoints' JSON use.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::AgentError;

/// The learned networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Architecture {
    /// VIENNA, the paper's agent ([`crate::vienna::Vienna`]).
    Vienna,
    /// The Seq2Seq baseline of VLN-CE ([`crate::seq2seq::Seq2Seq`]).
    Seq2Seq,
}

impl Architecture {
    /// Every architecture, in the order error messages list them.
    pub const ALL: [Architecture; 2] = [Architecture::Vienna, Architecture::Seq2Seq];

    /// The name scenarios and reports use.
    pub fn name(self) -> &'static str {
        match self {
            Architecture::Vienna => "vienna",
            Architecture::Seq2Seq => "seq2seq",
        }
    }

    /// The name as the paper writes it, for reports.
    pub fn paper_name(self) -> &'static str {
        match self {
            Architecture::Vienna => "VIENNA",
            Architecture::Seq2Seq => "Seq2Seq",
        }
    }
}

/// The sizes a network can be built at without writing out its configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Preset {
    /// Small enough to step many slots on a CPU ([`crate::perception::PerceptionConfig::cpu_small`]).
    CpuSmall,
    /// The paper's sizes ([`crate::perception::PerceptionConfig::paper`]).
    Paper,
}

impl Preset {
    /// Every preset, in the order error messages list them.
    pub const ALL: [Preset; 2] = [Preset::CpuSmall, Preset::Paper];

    /// The name scenarios and the command line use.
    pub fn name(self) -> &'static str {
        match self {
            Preset::CpuSmall => "cpu-small",
            Preset::Paper => "paper",
        }
    }
}

/// Finds the choice called `text` among `choices`, or says which names `kind` knows.
fn parse_name<T: Copy>(
    text: &str,
    kind: &str,
    choices: &[T],
    name: impl Fn(T) -> &'static str,
) -> Result<T, AgentError> {
    choices
        .iter()
        .copied()
        .find(|&choice| name(choice) == text)
        .ok_or_else(|| {
            let known: Vec<&str> = choices.iter().map(|&choice| name(choice)).collect();
            AgentError::Config(format!(
                "unknown {kind} {text:?}; known: {}",
                known.join(", ")
            ))
        })
}

impl FromStr for Architecture {
    type Err = AgentError;

    fn from_str(text: &str) -> Result<Self, AgentError> {
        parse_name(text, "architecture", &Self::ALL, Self::name)
    }
}

impl FromStr for Preset {
    type Err = AgentError;

    fn from_str(text: &str) -> Result<Self, AgentError> {
        parse_name(text, "preset", &Self::ALL, Self::name)
    }
}

impl fmt::Display for Architecture {
    fn fmt(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        formatter.write_str(self.name())
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        formatter.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_serde_writes_the_same_names() {
        for architecture in Architecture::ALL {
            assert_eq!(
                architecture.name().parse::<Architecture>().unwrap(),
                architecture
            );
            assert_eq!(
                serde_json::to_string(&architecture).unwrap(),
                format!("{:?}", architecture.name())
            );
        }
        for preset in Preset::ALL {
            assert_eq!(preset.to_string().parse::<Preset>().unwrap(), preset);
            assert_eq!(
                serde_json::from_str::<Preset>(&format!("{:?}", preset.name())).unwrap(),
                preset
            );
        }
    }

    #[test]
    fn unknown_names_list_the_known_ones() {
        let error = "huge".parse::<Preset>().unwrap_err().to_string();
        assert!(
            error.contains("\"huge\"") && error.contains("cpu-small, paper"),
            "{error}"
        );
        let error = "lstm".parse::<Architecture>().unwrap_err().to_string();
        assert!(error.contains("vienna, seq2seq"), "{error}");
    }
}
