"""circuitgen: the analog strain + force feedback controller of a piezoelectric
nanopositioner (Fleming & Leang, Sensors and Actuators A 161, 2010), synthesised
as an op-amp netlist with orderable values and proven in ngspice.

The pipeline, one package a layer (docs/architecture.md)::

    core -> model -> analysis -> synth -> io -> emit -> sim -> verify -> report
    (errors,  (design,  (budgets,    (values) (netlists, (models,  (ngspice) (checks) (HTML)
     units)    parts,    response,            folder,    schematic)
               circuit,  tolerance)           read-back)
               ideal)
                                   ... -> montecarlo, identify -> build, cli
"""

__version__ = "0.1.0"
