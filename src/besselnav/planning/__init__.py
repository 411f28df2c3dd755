"""Planning: certified closed-form segments over a known map (the planned avoidance mode)."""
