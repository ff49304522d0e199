use candle_core::{Result, Tensor};
use candle_nn::VarBuilder;
use vxn_components::Task;

use super::vienna_config::ViennaConfig;
use crate::nn::{DecoderLayer, KeyValueCache, LayerNorm, TaskGroups, causal_mask};

/// The multitask planner `f_Mtp` (Eq. 9): Transformer decoder layers in which the target
/// queries `Q_t` attend over the history `ẽ_{1:t}`; the first `shared_planner_layers` are
/// shared by all tasks, the rest private to each task, and rows are routed to their task's
/// private layers. Gives the context `C_t` `[N, d]`, layer-normalised at the end as pre-norm
/// stacks are.
#[derive(Clone, Debug)]
pub struct MultitaskPlanner {
    shared: Vec<DecoderLayer>,
    /// Each served task's private layers (VarBuilder `private.<task name>.<layer>`).
    private: Vec<(Task, Vec<DecoderLayer>)>,
    output_norm: LayerNorm,
}

impl MultitaskPlanner {
    /// The planner of `config`, with private layers for each of its tasks.
    pub fn new(config: &ViennaConfig, vb: VarBuilder) -> Result<Self> {
        let d = config.perception.hidden_size;
        let layer = |vb: VarBuilder| {
            DecoderLayer::new(d, config.attention_heads, config.mlp_hidden_size, vb)
        };
        let shared = (0..config.shared_planner_layers)
            .map(|index| layer(vb.pp("shared").pp(index)))
            .collect::<Result<_>>()?;
        let private = config
            .perception
            .tasks
            .iter()
            .map(|&task| {
                let task_vb = vb.pp("private").pp(task.name());
                let layers = (0..config.private_planner_layers())
                    .map(|index| layer(task_vb.pp(index)))
                    .collect::<Result<_>>()?;
                Ok((task, layers))
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            shared,
            private,
            output_norm: LayerNorm::new(d, vb.pp("output_norm"))?,
        })
    }

    /// Layers every row passes (shared plus its task's private ones): key/value caches per slot.
    pub fn depth(&self) -> usize {
        self.shared.len() + self.private.first().map_or(0, |(_, layers)| layers.len())
    }

    fn private_layers(&self, task: Task) -> Result<&[DecoderLayer]> {
        self.private
            .iter()
            .find(|(served, _)| *served == task)
            .map(|(_, layers)| layers.as_slice())
            .ok_or_else(|| {
                candle_core::Error::Msg(format!("no planner layers for {}", task.name()))
            })
    }

    /// Whole episodes: queries `[episodes, steps, N, d]` over history `[episodes, steps, d]`,
    /// episode `b` of task `tasks[b]` → `C` `[episodes, steps, N, d]`.
    pub fn forward(&self, queries: &Tensor, history: &Tensor, tasks: &[Task]) -> Result<Tensor> {
        let (_, steps, count, _) = queries.dims4()?;
        let mask = causal_mask(steps, count, queries.device())?;
        let shared = self.shared.iter().try_fold(queries.clone(), |x, layer| {
            layer.forward(&x, history, &mask)
        })?;
        let groups = TaskGroups::new(tasks, queries.device())?;
        let context = groups.apply(&shared, |group, x| {
            let history = if groups.groups().len() == 1 {
                history.clone()
            } else {
                history.index_select(group.indices(), 0)?
            };
            self.private_layers(group.task)?
                .iter()
                .try_fold(x.clone(), |x, layer| layer.forward(&x, &history, &mask))
        })?;
        self.output_norm.forward(&context)
    }

    /// Appends each row's newest history token `[rows, d]` to the caches of every layer the
    /// row passes (row `r` of task `tasks[r]`), without computing the context.
    pub fn extend_memory(
        &self,
        history: &Tensor,
        tasks: &[Task],
        caches: &mut [&mut [KeyValueCache]],
    ) -> Result<()> {
        for (index, layer) in self.shared.iter().enumerate() {
            let mut layer_caches: Vec<&mut KeyValueCache> =
                caches.iter_mut().map(|row| &mut row[index]).collect();
            layer.extend_memory(history, &mut layer_caches)?;
        }
        for (row, (caches, &task)) in caches.iter_mut().zip(tasks).enumerate() {
            let token = history.narrow(0, row, 1)?;
            for (offset, layer) in self.private_layers(task)?.iter().enumerate() {
                layer.extend_memory(&token, &mut [&mut caches[self.shared.len() + offset]])?;
            }
        }
        Ok(())
    }

    /// One step: queries `[rows, N, d]`, each row's newest history token `[rows, d]`, row `r`
    /// of task `tasks[r]` with one cache per layer in `caches[r]` → `C_t` `[rows, N, d]`.
    pub fn forward_cached(
        &self,
        queries: &Tensor,
        history: &Tensor,
        tasks: &[Task],
        caches: &mut [&mut [KeyValueCache]],
    ) -> Result<Tensor> {
        let mut x = queries.clone();
        for (index, layer) in self.shared.iter().enumerate() {
            let mut layer_caches: Vec<&mut KeyValueCache> =
                caches.iter_mut().map(|row| &mut row[index]).collect();
            x = layer.forward_cached(&x, history, &mut layer_caches)?;
        }
        let groups = TaskGroups::new(tasks, queries.device())?;
        let shared_depth = self.shared.len();
        let context = groups.apply(&x, |group, x| {
            let history = if groups.groups().len() == 1 {
                history.clone()
            } else {
                history.index_select(group.indices(), 0)?
            };
            let mut group_caches: Vec<&mut [KeyValueCache]> = caches
                .iter_mut()
                .enumerate()
                .filter(|(row, _)| group.rows.binary_search(row).is_ok())
                .map(|(_, row)| &mut **row)
                .collect();
            let mut x = x.clone();
            for (offset, layer) in self.private_layers(group.task)?.iter().enumerate() {
                let mut layer_caches: Vec<&mut KeyValueCache> = group_caches
                    .iter_mut()
                    .map(|row| &mut row[shared_depth + offset])
                    .collect();
                x = layer.forward_cached(&x, &history, &mut layer_caches)?;
            }
            Ok(x)
        })?;
        self.output_norm.forward_inference(&context)
    }
}
