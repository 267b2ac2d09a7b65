"""circuitgen: the analog strain + force feedback controller of a piezoelectric
nanopositioner (Fleming & Leang, Sensors and Actuators A 161, 2010), synthesised
as an op-amp netlist with orderable values and proven in ngspice.

The pipeline, one module a step::

    design  ->  ideal  ->  synth  ->  circuit  ->  netlist / bom  ->  spice
    (inputs)   (python-    (values)  (parts and   (emitters)         (ngspice
               control)               nets)                           driver)
"""

__version__ = "0.1.0"
