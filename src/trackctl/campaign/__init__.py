"""Campaigns: Monte Carlo and grid studies over a scenario, and gain tuning.

- ``spec``: campaign files and their expansion into cases (grid × draws × seeds);
- ``batch``: one batch of runs, built and vmapped;
- ``executors``: local (in process or worker processes) and Ray;
- ``record`` and ``summary``: the runs in the results store, and their statistics;
- ``runner``: plan, evaluate, record, resume;
- ``pso``, ``grad`` and ``tune``: gain tuning by swarm and by gradient through the loop.
"""
