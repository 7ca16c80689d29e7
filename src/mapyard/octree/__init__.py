"""octree."""
