"""Teachers: the oracle of Appendix B.2 (and, behind the same interface, noisy and human teachers)."""

from inquire_opt.teachers.oracle import ORACLE_ANSWERS, OracleTeacher

__all__ = ["OracleTeacher", "ORACLE_ANSWERS"]
