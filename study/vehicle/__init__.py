"""The vehicle's own software: what runs on board one I-AUV.

Agent, potential fields, distance estimation, controllers, attitude filter and the message protocol.
Nothing here imports ``study.world``: an agent sees only its own sensors and its inbox.
"""
