"""The simulated world that hosts the vehicles.

The multibody (through ``mbs_models``), sensor models, the acoustic channel, thruster dynamics, the
surface vehicle, scenarios, the once-per-step hook and the runner that stores the time series.
"""
