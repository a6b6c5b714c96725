"""The course's learning algorithms, one module per family: tabular, tile coding with linear Sarsa, fitted
value iteration, off-policy TD (Baird), DQN, REINFORCE, PPO, DDPG."""
