"""Physical constants shared by the core and the plugins, each defined once."""

#: Standard gravity g [m/s²].
GRAVITY = 9.81

#: Random close packing of monodisperse spheres: the largest solid fraction φ a bed may reach
#: (the Torquato branch of g0, thesis Eq. 3.5, diverges here).
RANDOM_CLOSE_PACKING = 0.64
