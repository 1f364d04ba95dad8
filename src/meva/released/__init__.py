"""The authors' released MEVA, VIBE and VAE checkpoints, run by the project's own networks.

:mod:`meva.released.files` reads a released file safely and tells its kind;
:mod:`meva.released.weights` builds the project's model at the file's sizes and maps every
tensor; :mod:`meva.released.stage` imports a file into the run store (``released.checkpoint``)
so that ``stage=eval``, ``stage=predict`` and the report use it like a trained artifact.
"""
