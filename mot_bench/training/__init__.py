"""The one training framework every trainer uses: the vMF / ArcFace (:mod:`mot_bench.reid.train`) and SimCLR
(:mod:`mot_bench.reid.simclr`) encoders and the learned detector (:mod:`mot_bench.centernet.train`).

- :mod:`.loop`: determinism (seed, deterministic kernels, a fixed thread count, one generator per epoch), shuffled
  batches, the epoch, ``resume.pt`` after every epoch and the exact resume of an interrupted run (:func:`.loop.fit`);
- :mod:`.checkpoint`: the files of a checkpoint folder (``model.pt`` weights-only, ``config.json`` with format and
  version, ``resume.pt``), read with one-line errors (:class:`.checkpoint.CheckpointError`);
- :mod:`.schedule`: the optimiser schedule's fields, defaults and checks, in one place (:class:`.schedule.Schedule`);
- :mod:`.ema`: the exponential moving average of weights the detector keeps.

A trainer supplies what differs (its model and optimiser, the loss of one batch, what it validates and keeps);
this package owns what must not differ between them, because it decides the weights and the files.
"""
