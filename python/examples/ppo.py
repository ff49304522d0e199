"""A short CleanRL-style PPO in PyTorch on vxn's batched environment: one small network for
every task, acting on the 12 depth sub-views, the task and the target category, trained on
streamed training episodes. It is a starting point to copy, not a tuned agent.

    pip install ./python torch      # torch: see https://pytorch.org for the wheel of your machine
    python python/examples/ppo.py --updates 20
"""

import argparse
import time

import numpy as np
import torch
from torch import nn

import vxn


def parse_arguments():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/quickstart.toml")
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=64, help="steps per rollout")
    parser.add_argument("--updates", type=int, default=50)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--learning-rate", type=float, default=2.5e-4)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--gae-lambda", type=float, default=0.95)
    parser.add_argument("--clip", type=float, default=0.2)
    parser.add_argument("--epochs", type=int, default=2)
    parser.add_argument("--minibatches", type=int, default=4)
    return parser.parse_args()


class Agent(nn.Module):
    """Depth sub-views through a small CNN, plus embeddings of the task and object category."""

    def __init__(self, depth_side: int):
        super().__init__()
        self.depth = nn.Sequential(
            nn.Conv2d(12, 32, 5, stride=2), nn.ReLU(),
            nn.Conv2d(32, 64, 3, stride=2), nn.ReLU(),
            nn.Flatten(),
        )
        with torch.no_grad():
            features = self.depth(torch.zeros(1, 12, depth_side, depth_side)).shape[1]
        self.task = nn.Embedding(len(vxn.TASKS), 16)
        self.category = nn.Embedding(vxn.OBJECT_CATEGORIES + 1, 16)
        self.body = nn.Sequential(nn.Linear(features + 32, 256), nn.ReLU())
        self.actor = nn.Linear(256, vxn.ACTION_COUNT)
        self.critic = nn.Linear(256, 1)

    def forward(self, depth, task, category):
        hidden = self.body(torch.cat([self.depth(depth), self.task(task), self.category(category)], 1))
        return self.actor(hidden), self.critic(hidden).squeeze(1)


def tensors(observations, depth_max):
    return (
        torch.as_tensor(np.array(observations["depth"]) / depth_max, dtype=torch.float32),
        torch.as_tensor(np.array(observations["task"])),
        torch.as_tensor(np.array(observations["object_category"])),
    )


def main():
    arguments = parse_arguments()
    torch.manual_seed(arguments.seed)
    env = vxn.VectorEnv(
        arguments.scenario,
        num_envs=arguments.num_envs,
        seed=arguments.seed,
        overrides={"render.rgb": False, "render.depth_resolution": 32},
    )
    depth_max = env._simulator.depth_max
    agent = Agent(env.single_observation_space["depth"].shape[-1])
    optimizer = torch.optim.Adam(agent.parameters(), lr=arguments.learning_rate, eps=1e-5)
    n, t = arguments.num_envs, arguments.steps
    observations, _ = env.reset(seed=arguments.seed)
    started = time.time()
    for update in range(arguments.updates):
        depths, tasks, categories, actions, log_probs, values, rewards, dones = ([] for _ in range(8))
        successes = []
        for _ in range(t):
            depth, task, category = tensors(observations, depth_max)
            with torch.no_grad():
                logits, value = agent(depth, task, category)
            distribution = torch.distributions.Categorical(logits=logits)
            action = distribution.sample()
            observations, reward, terminated, truncated, infos = env.step(action.numpy())
            depths.append(depth), tasks.append(task), categories.append(category)
            actions.append(action), log_probs.append(distribution.log_prob(action)), values.append(value)
            rewards.append(torch.as_tensor(reward, dtype=torch.float32))
            dones.append(torch.as_tensor(terminated | truncated, dtype=torch.float32))
            if "final_info" in infos:
                successes.extend(infos["final_info"]["success"][infos["_final_info"]])
        with torch.no_grad():
            _, next_value = agent(*tensors(observations, depth_max))
        advantages = torch.zeros(t, n)
        last = torch.zeros(n)
        for step in reversed(range(t)):
            following = next_value if step == t - 1 else values[step + 1]
            delta = rewards[step] + arguments.gamma * following * (1 - dones[step]) - values[step]
            last = delta + arguments.gamma * arguments.gae_lambda * (1 - dones[step]) * last
            advantages[step] = last
        returns = advantages + torch.stack(values)
        batch = [torch.cat(x) for x in (depths, tasks, categories)] + [
            torch.cat(actions), torch.cat(log_probs), advantages.flatten(), returns.flatten()
        ]
        size = n * t
        for _ in range(arguments.epochs):
            for indices in torch.randperm(size).chunk(arguments.minibatches):
                depth, task, category, action, old_log_prob, advantage, target = (x[indices] for x in batch)
                logits, value = agent(depth, task, category)
                distribution = torch.distributions.Categorical(logits=logits)
                ratio = (distribution.log_prob(action) - old_log_prob).exp()
                advantage = (advantage - advantage.mean()) / (advantage.std() + 1e-8)
                policy_loss = -torch.min(
                    ratio * advantage, ratio.clamp(1 - arguments.clip, 1 + arguments.clip) * advantage
                ).mean()
                loss = policy_loss + 0.5 * (value - target).pow(2).mean() - 0.01 * distribution.entropy().mean()
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
                optimizer.step()
        frames = (update + 1) * size
        success_rate = np.mean(successes) if successes else float("nan")
        print(
            f"update {update + 1:4}  frames {frames:8}  frames/s {frames / (time.time() - started):7.0f}  "
            f"episodes {len(successes):4}  SR {success_rate:.3f}  loss {loss.item():.3f}"
        )
    env.close()


if __name__ == "__main__":
    main()
