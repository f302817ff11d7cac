"""Test helper: an fmpy FMU2Slave whose FMI logger keeps (status, message) pairs."""
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions,
                       fmi2CallbackLoggerTYPE)


def logging_slave(md, unzip_dir, instance_name, model_identifier=None):
    """Instantiate an FMU (set up at t = 0) and return (slave, log, callbacks); keep the
    callbacks alive as long as the slave."""
    log = []
    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, inst, st, cat, msg: log.append((st, msg.decode())))
    # fmpy's calloc/free (a Python-owned buffer would be freed while the FMU holds it)
    cb.allocateMemory = defaultCallbacks.allocateMemory
    cb.freeMemory = defaultCallbacks.freeMemory
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip_dir,
                  modelIdentifier=model_identifier or md.coSimulation.modelIdentifier,
                  instanceName=instance_name)
    s.instantiate(callbacks=cb)
    s.setupExperiment(startTime=0.0)
    return s, log, cb
