"""Default hyper-parameters of the re-ID encoders, VOS and SimCLR, free of torch.

They live apart from the models so that ``mot-bench --help`` (whose ``train`` options print them) starts
without importing torch (~1-4 s). The training modules read them from here; nothing else defines them.
"""
from __future__ import annotations

from typing import Any

BACKBONES = ("small", "wrn50_2")

# Adam; lr x lr_gamma every lr_step epochs (StepLR). ``small`` converges on 2 CPU cores; ``wrn50_2`` is thesis 6.2.1.3.
DEFAULT_SCHEDULES: dict[str, dict[str, Any]] = {
    "small": {"epochs": 12, "lr": 1e-3, "lr_step": 4, "lr_gamma": 0.5},
    "wrn50_2": {"epochs": 50, "lr": 0.2, "lr_step": 25, "lr_gamma": 0.5},
}

# Virtual Outlier Synthesis (thesis 6.1, algorithm 2; mot_bench.reid.vos).
VOS_QUEUE = 500  # thesis 6.2.1.3
VOS_SAMPLES = 1000  # thesis 6.2.1.3
VOS_EPSILON_TWO_DATASETS = 1e-4  # thesis 6.2.1.3 (ID P-DESTRE vs OOD CUHK03): the re-ID protocol
VOS_EPSILON_ONE_DATASET = 1e-3  # thesis 6.2.2 (one dataset split 70/30 by identity): the ood protocol
VOS_GAMMA = 0.1  # eq. 16, thesis 6.2.1.3
VOS_WARMUP = 5  # epochs without synthesis: ~40 % of the 12-epoch schedule, as VOS (40 of 100 epochs)
VOS_HEAD_LR_FACTOR = 10.0  # the logistic layer's learning rate relative to the encoder's (see vos.py)
VOS_RIDGE = 1e-4  # added to the shared covariance's diagonal (VOS reference code)

# SimCLR (mot_bench.reid.simclr).
SIMCLR_TEMPERATURE = 0.5  # SimCLR's CIFAR-10 setting
# Chosen like the supervised ``small`` schedule (not tuned on validation).
SIMCLR_SCHEDULE: dict[str, Any] = dict(DEFAULT_SCHEDULES["small"])
SIMCLR_CROP_MIN_SCALE = 0.2  # SimCLR's 0.08 leaves too little of a 64x48 patch
SIMCLR_COLOR_STRENGTH = 0.5  # SimCLR's CIFAR strength
