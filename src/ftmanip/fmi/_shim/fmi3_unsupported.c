/*
 * fmi3_unsupported.c -- the FMI 3.0 functions this FMU does not declare it can do (the front end's
 * parts: fmi3_front.h): model exchange and scheduled execution (instantiation refused), event mode,
 * clocks, dependencies, directional and adjoint derivatives, configuration mode.  Each logs why
 * with fmi3Error and returns it.
 */
#include "fmi3_front.h"

/* ------------------------------------------- the other interface types: instantiation refused */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateModelExchange: this FMU implements "
                   "co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    ftm3_log_plain(logMessage, instanceEnvironment, fmi3Error, "fmi3InstantiateScheduledExecution: this FMU implements "
                   "co-simulation only");
    return NULL;
}

/* ---------------------------------------------------------------------------- event mode */
fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    ENTER(c, "fmi3EnterEventMode");
    ftm3_logf(s, fmi3Error, "fmi3EnterEventMode: this FMU has no event mode (hasEventMode is false)");
    st = fmi3Error;
    LEAVE();
}

fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    ENTER(c, "fmi3EnterStepMode");
    ftm3_logf(s, fmi3Error, "fmi3EnterStepMode: this FMU has no event mode; it is in step mode after "
              "fmi3ExitInitializationMode");
    st = fmi3Error;
    LEAVE();
}

/* --------------------------------------------------- what this FMU does not declare it can do */
#define UNSUPPORTED(call, why)  { ENTER(c, call); ftm3_logf(s, fmi3Error, call ": " why); st = fmi3Error; LEAVE(); }
#define NO_CAP "this FMU does not provide it (see its modelDescription.xml)"

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference v, size_t* n)
{ (void)v; (void)n; UNSUPPORTED("fmi3GetNumberOfVariableDependencies", "the dependencies are in the modelDescription.xml") }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t e[], fmi3ValueReference i[],
                                       size_t ei[], fmi3DependencyKind k[], size_t n)
{ (void)d; (void)e; (void)i; (void)ei; (void)k; (void)n; UNSUPPORTED("fmi3GetVariableDependencies", "the dependencies are in the modelDescription.xml") }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
                                        fmi3Float64 sens[], size_t nsens)
{ (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens; UNSUPPORTED("fmi3GetDirectionalDerivative", NO_CAP) }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk, const fmi3Float64 seed[], size_t ns,
                                    fmi3Float64 sens[], size_t nsens)
{ (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nsens; UNSUPPORTED("fmi3GetAdjointDerivative", NO_CAP) }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3EnterConfigurationMode", "this FMU has no structural parameters")
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) UNSUPPORTED("fmi3ExitConfigurationMode", "this FMU has no structural parameters")
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{ (void)vr; (void)n; (void)v; UNSUPPORTED("fmi3GetClock", "this FMU has no clocks") }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{ (void)vr; (void)n; (void)v; UNSUPPORTED("fmi3SetClock", "this FMU has no clocks") }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 i[],
                                  fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)i; (void)q; UNSUPPORTED("fmi3GetIntervalDecimal", "this FMU has no clocks") }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[],
                                   fmi3UInt64 b[], fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)a; (void)b; (void)q; UNSUPPORTED("fmi3GetIntervalFraction", "this FMU has no clocks") }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 s_[])
{ (void)vr; (void)n; (void)s_; UNSUPPORTED("fmi3GetShiftDecimal", "this FMU has no clocks") }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 a[], fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3GetShiftFraction", "this FMU has no clocks") }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 i[])
{ (void)vr; (void)n; (void)i; UNSUPPORTED("fmi3SetIntervalDecimal", "this FMU has no clocks") }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                   const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3SetIntervalFraction", "this FMU has no clocks") }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s_[])
{ (void)vr; (void)n; (void)s_; UNSUPPORTED("fmi3SetShiftDecimal", "this FMU has no clocks") }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 a[],
                                const fmi3UInt64 b[])
{ (void)vr; (void)n; (void)a; (void)b; UNSUPPORTED("fmi3SetShiftFraction", "this FMU has no clocks") }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) UNSUPPORTED("fmi3EvaluateDiscreteStates", "this FMU has no event mode")
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean* a, fmi3Boolean* b, fmi3Boolean* d, fmi3Boolean* e,
                                    fmi3Boolean* f, fmi3Float64* t)
{ (void)a; (void)b; (void)d; (void)e; (void)f; (void)t; UNSUPPORTED("fmi3UpdateDiscreteStates", "this FMU has no event mode") }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) UNSUPPORTED("fmi3EnterContinuousTimeMode", "this FMU implements co-simulation only")
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean n, fmi3Boolean* e, fmi3Boolean* t)
{ (void)n; (void)e; (void)t; UNSUPPORTED("fmi3CompletedIntegratorStep", "this FMU implements co-simulation only") }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; UNSUPPORTED("fmi3SetTime", "this FMU implements co-simulation only") }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3SetContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n)
{ (void)d; (void)n; UNSUPPORTED("fmi3GetContinuousStateDerivatives", "this FMU implements co-simulation only") }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t n)
{ (void)e; (void)n; UNSUPPORTED("fmi3GetEventIndicators", "this FMU implements co-simulation only") }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3GetContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; UNSUPPORTED("fmi3GetNominalsOfContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t* n)
{ (void)n; UNSUPPORTED("fmi3GetNumberOfEventIndicators", "this FMU implements co-simulation only") }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t* n)
{ (void)n; UNSUPPORTED("fmi3GetNumberOfContinuousStates", "this FMU implements co-simulation only") }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 o[],
                                    fmi3Float64 v[], size_t nv)
{ (void)vr; (void)n; (void)o; (void)v; (void)nv; UNSUPPORTED("fmi3GetOutputDerivatives", NO_CAP) }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference r, fmi3Float64 t)
{ (void)r; (void)t; UNSUPPORTED("fmi3ActivateModelPartition", "this FMU implements co-simulation only") }
