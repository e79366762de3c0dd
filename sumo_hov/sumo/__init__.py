"""The only package that talks to SUMO: the session, network queries, site resolution, netconvert, SUMO's outputs."""
