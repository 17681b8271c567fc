"""The adapter of one fmpy co-simulation FMU instance to the stepping algorithm, what FMI 2.0 and
FMI 3.0 share: loading and instantiating, the raw FMI functions of the per-step calls, the output
and value-reference arrays, status checks and FMUError.  What an edition does its own way is in
its subclass (fmi2.py, fmi3.py)."""

from __future__ import annotations

import ctypes

from ftmanip.master.system import Component

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")  # the FMI status labels, by value


class FMUError(Exception):
    """An FMU call failed; the message names the time, the component, the call and its log."""

    def __init__(self, component: str, call: str, status: int, t: float | None, log):
        label = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        when = "" if t is None else f" at t = {t:.6g} s"
        last = f": {log[-1]}" if log else ""
        super().__init__(f"{component}: {call}{when} returned {label}{last}")
        self.component, self.call, self.status, self.t, self.log = component, call, status, t, list(log)


class Slave:
    """One instantiated co-simulation FMU with pre-built arrays for its outputs and connected inputs.

    What the algorithm uses of it (and the C kernel through it):

    - ``raw_get``, ``raw_set``, ``raw_step``: the FMU's functions named ``GET``, ``SET``, ``STEP``,
      loaded without argtypes so that the caller's ctypes arguments go through unconverted (that
      conversion is 0.5 us of 1.9 us per getReal, measured), each returning the status as an int;
      ``instance`` is the FMU instance (an address), ``instance_p`` the same as a c_void_p;
    - ``outputs`` (names), their values ``out`` (c_double array) and ``out_index`` (name: index in
      ``out``), the ``n_connected`` connected ones first; ``out_vr`` the value references read;
      ``size_all`` / ``size_connected`` (c_size_t) the number of values of all outputs / of the
      connected ones;
    - ``fmi3``: whether the calls take the FMI 3.0 signatures (value counts after the arrays);
    - ``read``, ``write``, ``do_step``, ``inputs``, ``initialize``, ``free``; ``check`` turns a
      status above warning into FMUError.

    A subclass is one FMI version: its ``FMU`` (fmpy's slave class), the names of its functions,
    ``PLATFORM`` (the fmpy attribute naming its binaries folder), ``instantiate`` (called once,
    any exception becoming FMUError of the call ``INSTANTIATE``), ``layout`` (the output arrays)
    and the calls whose signatures differ."""

    FMU = None
    GET = SET = STEP = INSTANTIATE = ""
    PLATFORM = ""
    fmi3 = False

    def __init__(self, comp: Component, logging_on: bool = True, connected=()):
        self.name = comp.name
        self.comp = comp
        self.log: list[str] = []
        self.load(comp)
        try:
            self.instantiate(logging_on)
        except Exception:
            raise FMUError(self.name, self.INSTANTIATE, 4, None, self.log) from None
        self.instance = self.fmu.component
        lib = ctypes.PyDLL(self.library_path(comp))  # the library fmpy loaded: dlopen returns its handle
        self.raw_get, self.raw_set, self.raw_step = (getattr(lib, f) for f in (self.GET, self.SET, self.STEP))
        self.raw_get.restype = self.raw_set.restype = self.raw_step.restype = ctypes.c_int
        self.instance_p = ctypes.c_void_p(self.instance)
        self.layout(comp, connected)
        self.out_index = {n: i for i, n in enumerate(self.outputs)}
        self.dead = False

    def load(self, comp: Component):
        """Load the FMU's library into ``self.fmu`` (fmpy's ``FMU`` of this version)."""
        md = comp.model_description
        self.fmu = self.FMU(guid=md.guid, unzipDirectory=str(comp.unzip_dir),
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=comp.name)

    def instantiate(self, logging_on: bool):
        raise NotImplementedError

    def layout(self, comp, connected):
        """Build ``outputs``, ``n_connected``, ``out_vr``, ``out``, ``size_all``, ``size_connected``
        (and any other argument this version's per-step calls take)."""
        raise NotImplementedError

    @classmethod
    def library_path(cls, comp) -> str:
        """The FMU's binary for this platform, where fmpy loads it from."""
        import fmpy

        md = comp.model_description
        return str(comp.unzip_dir / "binaries" / getattr(fmpy, cls.PLATFORM) /
                   (md.coSimulation.modelIdentifier + fmpy.sharedLibraryExtension))

    def check(self, status, call, t=None):
        if status > 1:
            if status >= 4:
                self.dead = True  # fatal: no further call is allowed (pythonfmu freed it)
            raise FMUError(self.name, call, status, t, self.log)

    def call(self, name, *args, t=None):
        """Call an FMI function through fmpy's loaded ctypes pointer; FMUError above warning."""
        self.check(getattr(self.fmu.dll, name)(self.instance, *args), name, t)  # fmpy set its argtypes

    def teardown(self):
        """The calls that terminate and free the instance, in order."""
        raise NotImplementedError

    def free(self):
        """Terminate and free the instance unless a fatal status freed it; every call is tried,
        whatever the one before did (the run is over or already failed)."""
        if self.dead:
            return
        for call in self.teardown():
            try:
                call()
            except Exception:  # noqa: BLE001 - already in error; still free
                pass
