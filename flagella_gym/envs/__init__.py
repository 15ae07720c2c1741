"""Gymnasium environments on the free swimmer: ``Swim-v0`` (:mod:`.swim`) and
``Chemotaxis-v0`` (:mod:`.chemotaxis`), sharing :mod:`.base`; chemoattractant fields
(:mod:`.fields`), cached limit-cycle starts (:mod:`.limit_cycle`) and frames (:mod:`.render`).
The ids are registered by ``import flagella_gym``."""
