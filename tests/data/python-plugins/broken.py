"""A module that does not compile."""

def bind(self, region, params)
    return None
