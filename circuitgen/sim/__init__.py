"""Simulation: testbench decks, the ngspice runs, their results as objects."""

from .deck import Deck
from .results import RESULTS_FILE, Results, Spectrum, Trace
from .simulate import simulate

__all__ = ["Deck", "Results", "Spectrum", "Trace", "RESULTS_FILE", "simulate"]
