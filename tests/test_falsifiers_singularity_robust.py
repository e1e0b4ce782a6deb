"""The singularity_robust family's claims: every falsifier flips its claim, and each condition alone
can make its claim fail (``tests/falsifier_checks.py``)."""

from falsifier_checks import family_tests

(collected, test_every_falsifier_flips_its_claim,
 test_each_condition_alone_can_make_its_claim_fail) = family_tests("singularity_robust")
