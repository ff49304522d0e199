use candle_core::{DType, Result, Tensor};
use candle_nn::{Embedding, Init, Module, VarBuilder, embedding};
use vxn_components::{ObjectCategory, Task};

use super::intra_modal_encoders::IntraModalEncoders;
use super::perception_config::{PerceptionConfig, TargetEmbeddingVariant};
use crate::inputs::{Targets, expect_dims};
use crate::nn::BidirectionalLstm;
use crate::{AgentError, AgentResult};

/// The number of object categories `g_T` can name.
const CATEGORY_COUNT: usize = ObjectCategory::ALL.len();

/// The target embedding of some rows: `G` `[rows, M, d]` and its average `g` `[rows, d]`. The
/// paper calls `G` the target description; it is the network's encoding of the episode's
/// target ([`vxn_components::TargetDescription`]).
#[derive(Clone, Debug)]
pub struct TargetEmbedding {
    pub tokens: Tensor,
    pub mean: Tensor,
}

/// Builds the (augmented) target embedding `G` of Eq. 7 from each row's target: the goal
/// image through `f_Img` (`N_I` tokens), the goal sound through `f_Aud` (12 tokens), the
/// category as a class vector (1 token), the instruction as bidirectional-LSTM word vectors
/// (its length); each replicated cyclically to `N_G` tokens, absent tasks zero, with the four
/// learnable task embeddings `τ_I, τ_A, τ_T, τ_L`.
#[derive(Clone, Debug)]
pub struct TargetEmbeddingEncoder {
    category_embedding: Embedding,
    word_embedding: Embedding,
    instruction_encoder: BidirectionalLstm,
    /// `[4, d]`, rows in the order of [`Task::ALL`] (I, A, T, L).
    task_embeddings: Tensor,
    variant: TargetEmbeddingVariant,
    tasks: Vec<Task>,
    target_tokens: usize,
    vocabulary_size: usize,
    instruction_tokens: usize,
}

impl TargetEmbeddingEncoder {
    /// The encoder of `config`'s targets.
    pub fn new(config: &PerceptionConfig, vb: VarBuilder) -> Result<Self> {
        let d = config.hidden_size;
        let language = config.language;
        Ok(Self {
            category_embedding: embedding(CATEGORY_COUNT, d, vb.pp("category_embedding"))?,
            word_embedding: embedding(
                language.vocabulary_size,
                language.word_embedding_size,
                vb.pp("word_embedding"),
            )?,
            instruction_encoder: BidirectionalLstm::new(
                language.word_embedding_size,
                d / 2,
                vb.pp("instruction_encoder"),
            )?,
            task_embeddings: vb.get_with_hints(
                (Task::ALL.len(), d),
                "task_embeddings",
                Init::Randn {
                    mean: 0.0,
                    stdev: 1.0,
                },
            )?,
            variant: config.target_description,
            tasks: config.tasks.clone(),
            target_tokens: config.target_tokens(),
            vocabulary_size: language.vocabulary_size,
            instruction_tokens: language.instruction_tokens,
        })
    }

    /// The task embeddings `[4, d]` (I, A, T, L).
    pub fn task_embeddings(&self) -> &Tensor {
        &self.task_embeddings
    }

    /// Each task's padded target embedding `g'_k` `[rows, N_G, d]`, zero in the rows of other
    /// tasks, in the order of [`Task::ALL`].
    pub fn padded_targets(
        &self,
        targets: &Targets,
        encoders: &IntraModalEncoders,
    ) -> AgentResult<Vec<Tensor>> {
        let rows = targets.tasks.len();
        if let Some(task) = targets.tasks.iter().find(|task| !self.tasks.contains(task)) {
            return Err(AgentError::Input(format!(
                "a {} target given to a model serving {:?}",
                task.name(),
                self.tasks
            )));
        }
        let d = self.task_embeddings.dim(1)?;
        let device = self.task_embeddings.device();
        Task::ALL
            .iter()
            .map(|&task| {
                let task_rows = targets.rows_of(task);
                let zeros = Tensor::zeros((rows, self.target_tokens, d), DType::F32, device)?;
                if task_rows.is_empty() {
                    return Ok(zeros);
                }
                let embedded = self.embed(task, task_rows.len(), targets, encoders)?;
                let indices: Vec<u32> = task_rows.iter().map(|&row| row as u32).collect();
                let indices = Tensor::new(indices.as_slice(), device)?;
                Ok(zeros.index_add(&indices, &embedded, 0)?)
            })
            .collect()
    }

    /// `G` and `g` of `targets` (rows of any served tasks).
    pub fn forward(
        &self,
        targets: &Targets,
        encoders: &IntraModalEncoders,
    ) -> AgentResult<TargetEmbedding> {
        let padded = self.padded_targets(targets, encoders)?;
        let tokens = match self.variant {
            TargetEmbeddingVariant::Augmented => {
                let parts = padded
                    .iter()
                    .enumerate()
                    .map(|(task, part)| {
                        part.broadcast_add(&self.task_embeddings.get(task)?.reshape((1, 1, ()))?)
                    })
                    .collect::<Result<Vec<_>>>()?;
                Tensor::cat(&parts, 1)?
            }
            TargetEmbeddingVariant::EpisodicTarget => sum(&padded)?,
            TargetEmbeddingVariant::EpisodicTargetWithTaskEmbedding => {
                let task_ids: Vec<u32> = targets
                    .tasks
                    .iter()
                    .map(|task| task.index() as u32)
                    .collect();
                let task_ids = Tensor::new(task_ids.as_slice(), self.task_embeddings.device())?;
                let own_task = self
                    .task_embeddings
                    .index_select(&task_ids, 0)?
                    .unsqueeze(1)?;
                sum(&padded)?.broadcast_add(&own_task)?
            }
        };
        let mean = tokens.mean(1)?;
        Ok(TargetEmbedding { tokens, mean })
    }

    /// `g'_k` `[n, N_G, d]` of the `n` rows of `task`.
    fn embed(
        &self,
        task: Task,
        count: usize,
        targets: &Targets,
        encoders: &IntraModalEncoders,
    ) -> AgentResult<Tensor> {
        let missing =
            |kind: &str| AgentError::Input(format!("{count} {} rows but no {kind}", task.name()));
        let check_count = |tensor: &Tensor, kind: &str| -> AgentResult<()> {
            if tensor.dim(0)? != count {
                return Err(AgentError::Input(format!(
                    "{count} {} rows but {} {kind}",
                    task.name(),
                    tensor.dim(0)?
                )));
            }
            Ok(())
        };
        match task {
            Task::ImageGoal => {
                let images = targets
                    .goal_images
                    .as_ref()
                    .ok_or_else(|| missing("goal images"))?;
                check_count(images, "goal images")?;
                self.replicate(&encoders.encode_goal_images(images)?)
            }
            Task::AudioGoal => {
                let sounds = targets
                    .goal_sounds
                    .as_ref()
                    .ok_or_else(|| missing("goal sounds"))?;
                check_count(sounds, "goal sounds")?;
                self.replicate(&encoders.encode_goal_sounds(sounds)?)
            }
            Task::ObjectGoal => {
                let categories = targets
                    .object_categories
                    .as_ref()
                    .ok_or_else(|| missing("object categories"))?;
                expect_dims(categories, &[count], "object categories")?;
                let ids = categories.to_dtype(DType::U32)?;
                if ids
                    .to_vec1::<u32>()?
                    .iter()
                    .any(|&id| id as usize >= CATEGORY_COUNT)
                {
                    return Err(AgentError::Input(format!(
                        "object category ids must be below {CATEGORY_COUNT}"
                    )));
                }
                self.replicate(&self.category_embedding.forward(&ids)?.unsqueeze(1)?)
            }
            Task::Vln => {
                let instructions = targets
                    .instructions
                    .as_ref()
                    .ok_or_else(|| missing("instructions"))?;
                expect_dims(
                    &instructions.tokens,
                    &[count, self.instruction_tokens],
                    "instruction tokens",
                )?;
                let lengths = &instructions.lengths;
                if lengths.len() != count
                    || lengths
                        .iter()
                        .any(|&length| length == 0 || length > self.instruction_tokens)
                {
                    return Err(AgentError::Input(format!(
                        "instruction lengths {lengths:?} must be {count} values in 1..={}",
                        self.instruction_tokens
                    )));
                }
                let tokens = instructions.tokens.to_dtype(DType::U32)?;
                if tokens
                    .flatten_all()?
                    .to_vec1::<u32>()?
                    .iter()
                    .any(|&token| token as usize >= self.vocabulary_size)
                {
                    return Err(AgentError::Input(format!(
                        "instruction tokens must be below the vocabulary size {}",
                        self.vocabulary_size
                    )));
                }
                let words = self.word_embedding.forward(&tokens)?;
                let encoded = self.instruction_encoder.forward(&words, lengths)?;
                let cycle: Vec<u32> = lengths
                    .iter()
                    .flat_map(|&length| (0..self.target_tokens).map(move |i| (i % length) as u32))
                    .collect();
                let d = encoded.dim(2)?;
                let cycle =
                    Tensor::from_vec(cycle, (count, self.target_tokens, 1), encoded.device())?
                        .broadcast_as((count, self.target_tokens, d))?
                        .contiguous()?;
                Ok(encoded.contiguous()?.gather(&cycle, 1)?)
            }
        }
    }

    /// Replication padding of `[n, tokens, d]` to `[n, N_G, d]`: token `i` is token
    /// `i mod tokens`.
    fn replicate(&self, embedded: &Tensor) -> AgentResult<Tensor> {
        let tokens = embedded.dim(1)?;
        let cycle: Vec<u32> = (0..self.target_tokens)
            .map(|i| (i % tokens) as u32)
            .collect();
        let cycle = Tensor::new(cycle.as_slice(), embedded.device())?;
        Ok(embedded.index_select(&cycle, 1)?)
    }
}

fn sum(parts: &[Tensor]) -> Result<Tensor> {
    parts[1..]
        .iter()
        .try_fold(parts[0].clone(), |total, part| total + part)
}
