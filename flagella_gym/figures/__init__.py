"""Every figure the package draws (matplotlib, Agg), one module per subject:

* :mod:`.beats` -- a simulation result: kymographs, the head-frame beat cycle, the lab path;
* :mod:`.fits` -- fits to measured beats: modes, beat cycles, per-cell panels, Fig. 7's layout;
* :mod:`.policy_comparison` -- a policy comparison: success, time to source, final distance;
* :mod:`.chemotaxis_episode` -- a chemotaxis episode: the head path over the field, the approach;
* :mod:`.env_frame` -- the envs' ``rgb_array`` frame;
* :mod:`.wellposedness_map` -- the well-posedness map.

Each draws data it is handed (a Dataset, fits, outcomes, an env) and imports only the types it
draws; the code that computes them never imports a figure.
"""
