"""The compiled building blocks every layer above stands on, importing nothing of flexarm
but its numba glue (:mod:`flexarm._jit`, :mod:`flexarm._tuples`,
:mod:`flexarm._numba_internals`): a block of variants as structure-of-arrays lanes
(:mod:`.lanes`), a lane's row as one object (:mod:`.lanerow`), and the code generation that
instantiates a template module for a link model and a controller (:mod:`.codegen`)."""
