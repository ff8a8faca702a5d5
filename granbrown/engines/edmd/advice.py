"""The advice of a failed edmd replica, made consistent with the scene's own settings: the
kernel's messages name a remedy without knowing whether it is already in use."""
from ...errors import InelasticCollapseError, SimulationError

_COLLAPSE_REMEDY = "; set edmd.collapse_time > 0"
_BUDGET_REMEDY = "raise edmd.max_events_per_particle"


def run_with_advice(run, setup, seed):
    """run(setup, seed), with a collapse or budget error's advice fitted to `setup`."""
    try:
        return run(setup, seed)
    except InelasticCollapseError as err:
        raise InelasticCollapseError(collapse_advice(str(err), setup.collapse_time)) from None
    except SimulationError as err:
        text = str(err)
        if _BUDGET_REMEDY in text:
            raise SimulationError(text.replace(_BUDGET_REMEDY, "raise edmd.max_events_per_collision (the event "
                                               "budget per expected collision of each particle)")) from None
        raise


def collapse_advice(message, collapse_time):
    """The collapse message with a remedy that is not already in place."""
    head = message.split(_COLLAPSE_REMEDY)[0]
    if collapse_time > 0:
        return (f"{head}; the TC model was on (edmd.collapse_time = {collapse_time:g} mean free times) and did not "
                "prevent it: raise edmd.collapse_time (at most 1), or lower system.solid_fraction or raise "
                "system.alpha_g")
    return (f"{head}; set edmd.collapse_time > 0 (the TC model: collisions elastic within t_c of the last; "
            "default 1e-06)")
