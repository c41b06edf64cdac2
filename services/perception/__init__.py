"""Perception: fits the left and right walls to each scan (`wall_fit`, pure)
and publishes them on perception/wall (`node`)."""
