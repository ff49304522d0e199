//! VIENNA, the paper's versatile embodied navigation agent (§4), module for module.

mod episodic_history_encoder;
mod multisensory_integration;
mod multitask_planner;
mod navigation_token;
mod target_guided_cross_modal_encoder;
mod target_parser;
#[allow(clippy::module_inception)]
mod vienna;
mod vienna_config;

pub use episodic_history_encoder::EpisodicHistoryEncoder;
pub use multisensory_integration::MultisensoryIntegration;
pub use multitask_planner::MultitaskPlanner;
pub use navigation_token::NavigationToken;
pub use target_guided_cross_modal_encoder::TargetGuidedCrossModalEncoder;
pub use target_parser::TargetParser;
pub use vienna::{ModuleTimings, Vienna, ViennaState};
pub use vienna_config::ViennaConfig;

#[cfg(test)]
mod tests;
