"""lipwalk_drake: Drake implementation of online LIP biped walking with contact consistency."""
