use std::path::PathBuf;

/// What can go wrong building, running, saving or loading a navigation model.
#[derive(Debug, thiserror::Error)]
pub enum AgentError {
    /// A tensor operation failed (a bug, or inputs that passed validation but not candle).
    #[error("tensor operation failed: {0}")]
    Tensor(#[from] candle_core::Error),
    /// The model configuration is inconsistent.
    #[error("invalid model configuration: {0}")]
    Config(String),
    /// Inputs do not match the model's layout.
    #[error("invalid model input: {0}")]
    Input(String),
    /// Training data (gradients, rollout steps, loss rows) do not fit together.
    #[error("invalid training input: {0}")]
    Training(String),
    /// A policy could not choose its actions for a step.
    #[error("the {policy} policy cannot act: {source}")]
    Act {
        policy: &'static str,
        #[source]
        source: Box<AgentError>,
    },
    /// A checkpoint or weight file cannot be read, written or used.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
}

/// Results of this crate's model API.
pub type AgentResult<T> = Result<T, AgentError>;

impl AgentError {
    /// A file error about `path`.
    pub fn file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::File {
            path: path.into(),
            message: message.into(),
        }
    }
}
