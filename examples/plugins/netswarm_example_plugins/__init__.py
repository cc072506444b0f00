"""Example netswarm plug-ins, installed as a package of their own (see this directory's README.md).

* ``log_normal_shadowing`` (``netswarm.loss``): log-distance path loss with log-normal shadowing;
* ``olfati_saber`` (``netswarm.controller``): Olfati-Saber's flocking with a navigational feedback;
* ``swarm_radius`` (``netswarm.metric``): how far the swarm spreads from its centroid.
"""

__version__ = "0.1.0"
