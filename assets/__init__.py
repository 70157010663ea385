"""MJCF assets of ARoS and its world (shipped inside the ``aros_sim`` wheel)."""
