"""Drake LeafSystems of lipwalk_drake: thin wrappers around the floor-0 math."""
