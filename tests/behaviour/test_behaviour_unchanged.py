"""A refactoring changes no behaviour: env streams, shipped-source weights and artifact bytes as recorded.

See tests/behaviour/fingerprint.py (what is measured, and `--record` after a deliberate change).
"""

import json

import fingerprint as fp
import numpy as np
import pytest

RECORDED = json.loads(fp.RECORD.read_text())
SAME_MACHINE = RECORDED["machine"] == fp.machine_signature()


def test_every_shipped_artifact_is_byte_identical():
    assert fp.artifacts() == RECORDED["artifacts"]


@pytest.mark.parametrize("preset", fp.PRESETS)
def test_env_stream_is_unchanged(preset):
    digest, prefix = fp.stream(preset)
    if SAME_MACHINE:
        assert digest == RECORDED["streams"][preset]
    else:  # another CPU: the first steps, before chaos amplifies last-bit differences
        with np.load(fp.PREFIX) as stored:
            np.testing.assert_allclose(prefix, stored[preset], rtol=0, atol=1e-4)


def test_shipped_source_weights_on_a_fixed_context_are_unchanged():
    errors, weights = fp.weights()
    if SAME_MACHINE:
        import hashlib

        digest = hashlib.sha256(np.asarray(errors, np.float64).tobytes() + weights.tobytes()).hexdigest()
        assert digest == RECORDED["weights_sha256"]
    np.testing.assert_allclose(errors, RECORDED["errors"], rtol=1e-5)
    np.testing.assert_allclose(weights, RECORDED["weights"], rtol=1e-5, atol=1e-7)
