"""Gymnasium environments: the flexible arm with contact as a reinforcement-learning task
(optional extra ``flexarm[rl]``)."""
