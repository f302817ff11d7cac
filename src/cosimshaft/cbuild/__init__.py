"""Compiling C: the compiler calls (:mod:`.compiler`) and the build cache every compiled
artefact goes through (:mod:`.cache`). The ground floor: imports nothing of the project."""
