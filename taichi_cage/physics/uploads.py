"""Host arrays written into many fields by one kernel.

``field.from_numpy`` instantiates Taichi's copy kernel for each field it writes (the field is
a template argument), so building a simulation of a few dozen fields ran the kernel front end
and loaded a compiled kernel a few dozen times before the first step: most of the
simulation's construction time (docs/architecture.md, Runtime). :func:`write_fields` packs
the arrays into one f64 buffer and copies it out with one kernel, unrolled over the fields
at compile time. f64 holds every value the fields take exactly (integers below 2⁵³; an f32
field gets the nearest f32, the rounding ``astype`` makes), so the fields hold the same bits
as with ``from_numpy``.
"""

import numpy as np
import taichi as ti

#: fields per copy kernel: Taichi warns of long compiles above 32 unrolled iterations
FIELDS_PER_KERNEL = 32
#: field element types the packed buffer holds exactly
PACKED_DTYPES = (ti.f64, ti.f32, ti.i32)


def packable(field) -> bool:
    """Whether :func:`write_fields` can write ``field`` (a scalar or vector field of a packed
    type; anything else goes through ``from_numpy``)."""
    if field.dtype not in PACKED_DTYPES or len(field.shape) == 0:
        return False
    return getattr(field, "ndim", 0) in (0, 1)  # a scalar field or a vector field


def _components(field) -> int:
    return field.n if getattr(field, "ndim", 0) == 1 else 0


def write_fields(pairs: list[tuple]) -> None:
    """Write each ``(field, values)`` of ``pairs`` (values of the field's shape, a vector
    field's with a last axis of its length) with one kernel launch per
    ``FIELDS_PER_KERNEL`` fields."""
    if not pairs:
        return
    targets, chunks, offset = [], [], 0
    for field, values in pairs:
        comps = _components(field)
        shape = tuple(field.shape) + ((comps,) if comps else ())
        data = np.asarray(values, np.float64)
        if data.shape != shape:
            raise ValueError(f"an array of shape {data.shape} for a field of shape {shape}")
        chunks.append(data.ravel())
        targets.append((field, offset, tuple(field.shape), comps))
        offset += data.size
    buffer = np.concatenate(chunks)
    for first in range(0, len(targets), FIELDS_PER_KERNEL):
        _kernel(targets[first:first + FIELDS_PER_KERNEL])(buffer)


def _kernel(targets: list[tuple]):
    """The copy kernel of ``targets`` ((field, offset, shape, components) each): element I
    of a field is read at offset + its row-major index (times the components)."""

    @ti.kernel
    def copy_out(buffer: ti.types.ndarray(dtype=ti.f64, ndim=1)):
        for t in ti.static(range(len(targets))):
            field, offset, shape, comps = ti.static(*targets[t])
            for index in ti.grouped(field):
                flat = 0
                for d in ti.static(range(len(shape))):
                    flat = flat * shape[d] + index[d]
                if ti.static(comps == 0):
                    field[index] = ti.cast(buffer[offset + flat], field.dtype)
                else:
                    for c in ti.static(range(comps)):
                        field[index][c] = ti.cast(buffer[offset + flat * comps + c],
                                                  field.dtype)

    return copy_out


def _primitive(dtype):
    """Taichi's own object for a field's element type (kernel arguments are matched by
    identity, and a field's ``dtype`` is an equal but other object)."""
    for known in (ti.f64, ti.f32, ti.i32, ti.i64, ti.u8, ti.i8, ti.u32, ti.u64):
        if dtype == known:
            return known
    raise TypeError(f"no transfer kernel for fields of {dtype}")


def _host_shape(field) -> tuple:
    comps = _components(field)
    return tuple(field.shape) + ((comps,) if comps else ())


def field_reader(field):
    """A function returning ``field``'s values as a new array (``to_numpy``'s result):
    one kernel of its own, which spares ``to_numpy``'s per-call argument handling, most of
    a small field's download (docs/architecture.md, Runtime)."""
    from taichi.lang.util import to_numpy_type

    shape, dtype, comps = _host_shape(field), to_numpy_type(field.dtype), _components(field)

    @ti.kernel
    def read(out: ti.types.ndarray(dtype=_primitive(field.dtype), ndim=len(shape))):
        for index in ti.grouped(field):
            if ti.static(comps == 0):
                out[index] = field[index]
            else:
                for c in ti.static(range(comps)):
                    out[index, c] = field[index][c]

    def values() -> np.ndarray:
        out = np.empty(shape, dtype)
        read(out)
        ti.sync()
        return out

    return values


def fields_reader(fields):
    """A function returning the values of ``fields`` (a sequence of fields of one shape and
    element type) as a tuple of arrays, each ``to_numpy``'s result: one kernel and one
    launch for all of them (each kernel a process compiles costs its front end and the
    loading of its compiled code, docs/architecture.md, Runtime)."""
    from taichi.lang.util import to_numpy_type

    fields = tuple(fields)
    first = fields[0]
    shape, dtype, comps = _host_shape(first), to_numpy_type(first.dtype), _components(first)
    if any(_host_shape(f) != shape or f.dtype != first.dtype for f in fields):
        raise ValueError("fields_reader reads fields of one shape and element type")

    @ti.kernel
    def read_all(out: ti.types.ndarray(dtype=_primitive(first.dtype), ndim=len(shape) + 1)):
        for index in ti.grouped(first):
            for k in ti.static(range(len(fields))):
                if ti.static(comps == 0):
                    out[k, index] = fields[k][index]
                else:
                    for c in ti.static(range(comps)):
                        out[k, index, c] = fields[k][index][c]

    def values() -> tuple:
        out = np.empty((len(fields),) + shape, dtype)
        read_all(out)
        ti.sync()
        return tuple(out)

    return values


def field_writer(field, zeroed=()):
    """A function writing an array into ``field`` (``from_numpy``) and zeros into each field
    of ``zeroed`` (of ``field``'s shape), in one launch."""
    from taichi.lang.util import to_numpy_type

    shape, dtype, comps = _host_shape(field), to_numpy_type(field.dtype), _components(field)
    zeroed = tuple(zeroed)

    @ti.kernel
    def write(data: ti.types.ndarray(dtype=_primitive(field.dtype), ndim=len(shape))):
        for index in ti.grouped(field):
            if ti.static(comps == 0):
                field[index] = data[index]
            else:
                for c in ti.static(range(comps)):
                    field[index][c] = data[index, c]
            for z in ti.static(zeroed):
                z[index] = ti.zero(z[index])

    def assign(values) -> None:
        data = np.ascontiguousarray(values, dtype)
        if data.shape != shape:
            raise ValueError(f"an array of shape {data.shape} for a field of shape {shape}")
        write(data)

    return assign
