"""testbed.app: the Hydra app and its tools over the simulation and the library.

- :mod:`testbed.app.run`        -- ``hybridslam-run``: the Hydra entry point and ``run(cfg, ...)``
- :mod:`testbed.app.config`     -- the structured config (schemas derived from the dataclasses)
  and ``Settings``
- :mod:`testbed.app.sources`    -- where an episode comes from: the table ``SOURCES``
  (simulate, replay, dataset)
- :mod:`testbed.app.noise`      -- the noise the estimator assumes (``filter_*`` keys)
- :mod:`testbed.app.paths`      -- ``conf_dir()`` (the one finder of ``conf/``), world names
- :mod:`testbed.app.progress`   -- the tqdm bar
- :mod:`testbed.app.defaults`   -- the defaults table of docs/app.md, generated
- :mod:`testbed.app.outputs`    -- atomic writers of metrics, CSV, TUM
- :mod:`testbed.app.preflight`  -- the memory a particle filter needs, against the machine
- :mod:`testbed.app.rundir`     -- a run's folder: refuse / overwrite / resume, ``run_status.json``,
  signals
- :mod:`testbed.app.plots`      -- map and error figures (``plots_weights``: GA/PSO weights)
- :mod:`testbed.app.report`     -- ``hybridslam-report``: the paired sweep table
  interrupted, incomplete; metrics validation; runs split by world and noise
- :mod:`testbed.app.world_cli`  -- ``hybridslam-world``: render a world, write a random one
"""
