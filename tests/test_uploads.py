"""Fields written by the packed copy kernels (physics/uploads.py) hold what ``from_numpy``
writes, bit for bit, for scalar and vector fields of every packed type and for more fields
than one kernel takes; inside ``runtime.allocation`` the uploads and fills of a simulation's
fields are one launch each."""

import numpy as np
import taichi as ti

from taichi_cage.physics import runtime, uploads


def _field(dtype, shape, comps):
    return ti.Vector.field(comps, dtype, shape) if comps else ti.field(dtype, shape)


def _fields(count: int, rng) -> list[tuple]:
    """(field, values, reference field) triples of assorted shapes and types."""
    out = []
    kinds = [(ti.f64, (7,), 0), (ti.i32, (5,), 0), (ti.f32, (6,), 0), (ti.f64, (4, 3), 0),
             (ti.f64, (9,), 3), (ti.f32, (3,), 2), (ti.i32, (2, 5), 0)]
    for k in range(count):
        dtype, shape, comps = kinds[k % len(kinds)]
        full = shape + ((comps,) if comps else ())
        if dtype == ti.i32:
            values = rng.integers(-2**31, 2**31 - 1, size=full)
        else:
            values = rng.standard_normal(full) * 10.0 ** rng.integers(-8, 8, size=full)
        out.append((_field(dtype, shape, comps), values, _field(dtype, shape, comps)))
    return out


def test_packed_writes_equal_from_numpy_bit_for_bit():
    rng = np.random.default_rng(7)
    triples = _fields(uploads.FIELDS_PER_KERNEL + 5, rng)  # two kernels
    assert all(uploads.packable(f) for f, _, _ in triples)
    uploads.write_fields([(f, v) for f, v, _ in triples])
    for field, values, reference in triples:
        from taichi.lang.util import to_numpy_type

        reference.from_numpy(np.ascontiguousarray(values, to_numpy_type(reference.dtype)))
        got, want = field.to_numpy(), reference.to_numpy()
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_allocation_packs_uploads_and_fills_and_runs_the_rest_after():
    rng = np.random.default_rng(3)
    with runtime.allocation():
        a = ti.field(ti.f64, 11)
        b = ti.Vector.field(3, ti.f64, 4)
        c = ti.field(ti.f64, 6)
        scalar = ti.field(ti.f64, ())
        va, vb = rng.standard_normal(11), rng.standard_normal((4, 3))
        runtime.upload(a, va)
        runtime.later(lambda: scalar.__setitem__(None, 2.5))
        runtime.upload(b, vb)
        runtime.fill(c, -1.25)
        runtime.upload(a, 2 * va)  # a later write of the same field wins
    assert np.array_equal(a.to_numpy(), 2 * va)
    assert np.array_equal(b.to_numpy(), vb)
    assert np.array_equal(c.to_numpy(), np.full(6, -1.25))
    assert scalar[None] == 2.5


def test_a_wrong_shape_is_refused():
    field = ti.field(ti.f64, 3)
    try:
        uploads.write_fields([(field, np.zeros(4))])
    except ValueError as exc:
        assert "shape" in str(exc)
    else:
        raise AssertionError("a 4-array written into a 3-field")


def test_readers_and_writers_move_the_same_bits_as_to_and_from_numpy():
    rng = np.random.default_rng(11)
    for field, values, reference in _fields(7, rng):
        uploads.field_writer(field)(values)
        reference.from_numpy(np.ascontiguousarray(values, reference.to_numpy().dtype))
        got, want = uploads.field_reader(field)(), reference.to_numpy()
        assert got.dtype == want.dtype and got.shape == want.shape
        assert np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_a_writer_zeroes_its_companion_fields():
    x, v = ti.Vector.field(3, ti.f64, 5), ti.Vector.field(3, ti.f64, 5)
    v.from_numpy(np.ones((5, 3)))
    values = np.arange(15.0).reshape(5, 3)
    uploads.field_writer(x, (v,))(values)
    assert np.array_equal(x.to_numpy(), values)
    assert np.array_equal(v.to_numpy(), np.zeros((5, 3)))


def test_one_reader_of_several_fields_moves_each_ones_bits_as_to_numpy():
    rng = np.random.default_rng(12)
    force, hydro = ti.Vector.field(3, ti.f64, 9), ti.Vector.field(3, ti.f64, 9)
    force.from_numpy(rng.standard_normal((9, 3)))
    hydro.from_numpy(rng.standard_normal((9, 3)))
    got = uploads.fields_reader((force, hydro))()
    assert len(got) == 2
    for values, field in zip(got, (force, hydro), strict=True):
        want = field.to_numpy()
        assert values.dtype == want.dtype and values.shape == want.shape
        assert np.array_equal(values.view(np.uint8), want.view(np.uint8))
    try:
        uploads.fields_reader((force, ti.field(ti.f64, 9)))
    except ValueError as exc:
        assert "one shape" in str(exc)
    else:
        raise AssertionError("a vector and a scalar field read by one kernel")
