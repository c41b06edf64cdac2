"""Perception: per scan, publishes one `WallEstimate` on perception/wall
(`node`): the seed's least-squares wall fits (`wall_fit`), the robust RANSAC
side walls and the wall across the path ahead (`robust_fit`), the nearest
return in the front cone and the free lane ahead, composed by `estimate`."""
