"""sEMG conditioning: envelope (batch and streaming), MVC normalisation, activation."""

from .activation import activation, mvc_from_trial, normalise
from .pipeline import (
    EnvelopeConfig,
    EnvelopeDesign,
    EnvelopeFilter,
    EnvelopeState,
    design,
    envelope,
    envelope_init,
    envelope_step,
)

__all__ = [
    "EnvelopeConfig",
    "EnvelopeDesign",
    "EnvelopeFilter",
    "EnvelopeState",
    "activation",
    "design",
    "envelope",
    "envelope_init",
    "envelope_step",
    "mvc_from_trial",
    "normalise",
]
