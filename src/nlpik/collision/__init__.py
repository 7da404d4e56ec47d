"""Collision geometry: exact distances between capsules, spheres, boxes and half-spaces, written
once for CasADi symbols and numpy arrays (:mod:`nlpik.collision.distance`), world obstacles
(:mod:`nlpik.collision.obstacles`), and the pairs of a figure's capsules that may collide
(:mod:`nlpik.collision.pairs`)."""
