"""The machinery below the commands that agents/ and benchmarks/ share.

- :mod:`engine.rollout`: the one rollout loop (``rollout``, ``rollout_by_id``, ``Rollout``);
- :mod:`engine.policies`: ``load_policy``, every command's resolver of policy specs (controllers.registry's
  names, agents' ``.zip`` files);
- :mod:`engine.agent_file`: the saved agent's format (``save_agent``, ``load_agent``) and
  :mod:`engine.history`, the window of past observations a distilled student reads;
- :mod:`engine.atomic`: result files written atomically, output folders checked;
- :mod:`engine.scaleout`: Ray tasks (``--ray``).

Imports only go down: bilateral_env <- controllers <- engine <- agents <- benchmarks (tests/test_layers.py).
"""
