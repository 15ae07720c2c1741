"""Gymnasium environments on the free swimmer: ``Swim-v0`` (:mod:`.swim`) and
``Chemotaxis-v0`` (:mod:`.chemotaxis`), sharing :mod:`.base` and written over N swimmers in
:mod:`.task`; chemoattractant fields (:mod:`.fields`); the vector envs ``gym.make_vec`` returns
(:mod:`.batched` on the mechanistic rungs, :mod:`.phase_vector` on the phase rung).  The
swimmers the envs step come from the rungs (:mod:`flagella_gym.rungs`).  The ids are
registered by ``import flagella_gym``."""
