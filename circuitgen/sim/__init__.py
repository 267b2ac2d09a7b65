"""Simulation: testbench decks, the ngspice runs, their results as objects."""

from circuitgen.sim.deck import Deck
from circuitgen.sim.results import RESULTS_FILE, Results, Spectrum, Trace
from circuitgen.sim.simulate import simulate

__all__ = ["Deck", "Results", "Spectrum", "Trace", "RESULTS_FILE", "simulate"]
