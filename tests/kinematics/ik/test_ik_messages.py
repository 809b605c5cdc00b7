"""Messages of the inverse-kinematics modules that their own tests do not match."""

import pytest

import smarthand.kinematics.ik.anfis


def test_an_unknown_attribute_of_the_anfis_module_is_an_attribute_error():
    # the module's `__getattr__` (PEP 562) builds one name lazily and must refuse every other
    with pytest.raises(
        AttributeError, match=r"module 'smarthand\.kinematics\.ik\.anfis' has no attribute 'NoSuchThing'"
    ):
        smarthand.kinematics.ik.anfis.NoSuchThing  # noqa: B018
