"""Fitting models to measured beats: the RD model to a sweep's grid and refined off it
(:mod:`.sweep_fit`), the linear response models of Sartori et al. 2016
(:mod:`.linear_response`), and many cells at once with their summary table (:mod:`.cells`).
Reading the data (NPZ, CSV, MAT) is :mod:`flagella_gym.analysis.waveforms`."""
