"""What a costmap's cell holds: free, occupied or never seen (int8 values)."""

FREE, OCCUPIED, UNKNOWN = 0, 1, -1

__all__ = ["FREE", "OCCUPIED", "UNKNOWN"]
