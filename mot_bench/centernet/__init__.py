"""The learned pedestrian detector (a CenterNet-style centre-heatmap network, Zhou et al. 2019): network,
training targets and loss, decoding, training, checkpoints and detection evaluation.

The ``centernet`` detector plug-in (:mod:`mot_bench.detectors.centernet`) runs the committed per-fold
checkpoints (``mot_bench/models/detector/centernet/fold<K>``); ``mot-bench train --model detector`` makes them
and ``mot-bench detect`` scores any detector.
"""
