/* The master's hot loop in C: Jacobi communication steps of FMI 2.0 co-simulation units.
 *
 * cosim.fmi.adapter.JacobiCalls makes, for every communication step, fmi2SetReal of the external inputs
 * that change there, fmi2DoStep of every instance, at a recorded step fmi2GetReal of the recorded
 * variables (cosim.fmi.master.Recorder), then fmi2GetReal of every connected source, the copies of values
 * whose order differs, then fmi2SetReal of every target -- through ctypes, about 1 us of Python per call.
 * jacobi_steps makes exactly the same calls, with the same arguments, in the same order, for a block of
 * steps, and stops at the first call that returns more than fmi2Warning or at the first recorded value
 * that is not finite (Python then raises with the FMU's reason, or that the loop diverged). It is
 * compiled for the host when a C compiler is there (cosim.fmi.compiled_loop); otherwise the Python loop
 * runs.
 */
#include <math.h>
#include <stddef.h>

typedef void *fmi2Component;
typedef unsigned int fmi2ValueReference;
typedef int (*DoStepFunction)(fmi2Component, double, double, int);
typedef int (*GetRealFunction)(fmi2Component, const fmi2ValueReference *, size_t, double *);
typedef int (*SetRealFunction)(fmi2Component, const fmi2ValueReference *, size_t, const double *);

typedef struct {
    DoStepFunction function;
    fmi2Component component;
} DoStepCall;

typedef struct {
    GetRealFunction function;
    fmi2Component component;
    const fmi2ValueReference *references;
    size_t count;
    double *values;
} GetRealCall;

typedef struct {
    SetRealFunction function;
    fmi2Component component;
    const fmi2ValueReference *references;
    size_t count;
    const double *values;
} SetRealCall;

typedef struct {
    double *target;
    const double *source;
} Copy;

/* The external inputs of one FMU: before step k, if changes[k], row k of table (count values) is
 * copied into values and set. */
typedef struct {
    SetRealFunction function;
    fmi2Component component;
    const fmi2ValueReference *references;
    size_t count;
    double *values;
    const double *table;
    const unsigned char *changes;
} InputCall;

enum { FMI2_WARNING = 1 };

/* Steps k = first .. first + count - 1 of the schedule: the external inputs that change at k, doStep at
 * times[k] by steps[k], if record[k] the recorded variables read into the next row of rows (the reads'
 * values one after the other), then the exchange. record may be NULL: nothing recorded. The block ends
 * early, after the exchange, once `capacity` rows are recorded. Returns -1 when the block is done, with
 * *completed its steps and *recorded its rows; else the number of what failed -- do-steps 0 .. n_do - 1,
 * then gets, sets, inputs, reads, and n_do + n_get + n_set + n_in + n_read for a recorded value that is
 * not finite (its row not counted) -- with *completed the steps done before it and *status what the
 * failed call returned. */
long jacobi_steps(size_t first, size_t count, const double *times, const double *steps,
                  const InputCall *inputs, size_t n_in,
                  const DoStepCall *do_steps, size_t n_do, const GetRealCall *gets, size_t n_get,
                  const Copy *copies, size_t n_copy, const SetRealCall *sets, size_t n_set,
                  const unsigned char *record, const GetRealCall *reads, size_t n_read,
                  double *rows, size_t capacity, size_t *recorded,
                  size_t *completed, int *status)
{
    size_t k, i, j, width = 0;
    int result;
    double *row;
    for (i = 0; i < n_read; i++) {
        width += reads[i].count;
    }
    *recorded = 0;
    for (k = first; k < first + count; k++) {
        for (i = 0; i < n_in; i++) {
            if (!inputs[i].changes[k]) {
                continue;
            }
            for (j = 0; j < inputs[i].count; j++) {
                inputs[i].values[j] = inputs[i].table[k * inputs[i].count + j];
            }
            result = inputs[i].function(inputs[i].component, inputs[i].references, inputs[i].count,
                                        inputs[i].values);
            if (result > FMI2_WARNING) {
                *completed = k - first;
                *status = result;
                return (long)(n_do + n_get + n_set + i);
            }
        }
        for (i = 0; i < n_do; i++) {
            result = do_steps[i].function(do_steps[i].component, times[k], steps[k], 1);
            if (result > FMI2_WARNING) {
                *completed = k - first;
                *status = result;
                return (long)i;
            }
        }
        if (record != NULL && record[k]) {
            /* before anything is set: what the outputs are after the doStep */
            row = rows + *recorded * width;
            for (i = 0, j = 0; i < n_read; j += reads[i].count, i++) {
                result = reads[i].function(reads[i].component, reads[i].references, reads[i].count, row + j);
                if (result > FMI2_WARNING) {
                    *completed = k - first;
                    *status = result;
                    return (long)(n_do + n_get + n_set + n_in + i);
                }
            }
            for (j = 0; j < width; j++) {
                if (!isfinite(row[j])) {
                    *completed = k - first;
                    *status = 0;
                    return (long)(n_do + n_get + n_set + n_in + n_read);
                }
            }
            *recorded += 1;
        }
        for (i = 0; i < n_get; i++) {
            result = gets[i].function(gets[i].component, gets[i].references, gets[i].count, gets[i].values);
            if (result > FMI2_WARNING) {
                *completed = k - first;
                *status = result;
                return (long)(n_do + i);
            }
        }
        for (i = 0; i < n_copy; i++) {
            *copies[i].target = *copies[i].source;
        }
        for (i = 0; i < n_set; i++) {
            result = sets[i].function(sets[i].component, sets[i].references, sets[i].count, sets[i].values);
            if (result > FMI2_WARNING) {
                *completed = k - first;
                *status = result;
                return (long)(n_do + n_get + i);
            }
        }
        if (record != NULL && *recorded == capacity) {
            *completed = k - first + 1;
            return -1;
        }
    }
    *completed = count;
    return -1;
}
