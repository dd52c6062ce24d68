"""Learned gain schedulers: SB3 training (``bilateral-bench train``) and saved agents as policies.

A saved agent is loaded, like a baseline, with ``engine.policies.load_policy(spec)`` (the reader of
the ``.zip`` is :func:`engine.agent_file.load_agent`); it has the baselines' ``predict`` protocol.
Importing this package imports neither torch nor Stable-Baselines3; loading a model does.
"""
