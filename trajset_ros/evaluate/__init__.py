"""``trajset evaluate``: the served anchors scored on scenes the sets never saw (SPEC section 9).

Modules: :mod:`~trajset_ros.evaluate.scenes` (what one evaluation scene is; AV2 scenario
roots), :mod:`~trajset_ros.evaluate.methods` (the served set and the baselines),
:mod:`~trajset_ros.evaluate.scoring` (one scene scored), :mod:`~trajset_ros.evaluate.stats`
(groups and bootstrap intervals), :mod:`~trajset_ros.evaluate.outputs` (Markdown, CSV, JSON),
:mod:`~trajset_ros.evaluate.figure` (PNG), :mod:`~trajset_ros.evaluate.run` (the refusal rule,
the pool, the progress bar). ROS-free: bags are read by ``trajset_ros.apps.bag_scenes`` and
the live node is driven by ``trajset_ros.apps.replay_evaluation``.
"""
