"""Names of generated symbols: C identifiers that compile in C and C++ and clash with nothing.

A model's name names its CasADi Functions and the C symbols generated from them
(``NAME``, ``NAME_velocity``, ``NAME_jac``, ...), so it must be a C identifier that is not a
keyword of C (C89 to C23) or of C++ (the generated header is ``extern "C"`` for C++ users),
not a name of the C standard library the generated code includes or a user links with
(``exp``, ``sqrt``, ``malloc``, ...), and not CasADi's own prefix ``casadi_``.  A name that
starts with ``_`` is reserved to the implementation in C, so the rule asks for a letter first.
Readable without casadi (``export`` checks ``--name`` before loading it).
"""

from __future__ import annotations

import re

from ..core.exceptions import InputError

NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,62}")
"""Function names: C identifiers (they name the generated C symbols), at most 63 characters."""

C_KEYWORDS = frozenset("""
auto break case char const continue default do double else enum extern float for goto if inline
int long register restrict return short signed sizeof static struct switch typedef union unsigned
void volatile while _Alignas _Alignof _Atomic _Bool _Complex _Generic _Imaginary _Noreturn
_Static_assert _Thread_local alignas alignof bool constexpr false nullptr static_assert
thread_local true typeof typeof_unqual _BitInt _Decimal32 _Decimal64 _Decimal128
""".split())
CXX_KEYWORDS = frozenset("""
and and_eq asm bitand bitor catch char8_t char16_t char32_t class compl concept consteval
constinit const_cast co_await co_return co_yield decltype delete dynamic_cast explicit export
friend mutable namespace new noexcept not not_eq operator or or_eq private protected public
reinterpret_cast requires static_cast template this throw try typeid typename using virtual
wchar_t xor xor_eq
""".split())
C_LIBRARY_NAMES = frozenset("""
abs acos acosh asin asinh atan atan2 atanh cbrt ceil copysign cos cosh erf erfc exp exp2 expm1
fabs fdim floor fma fmax fmin fmod frexp hypot ldexp lgamma log log10 log1p log2 logb lround
modf nan nearbyint pow remainder rint round scalbn sin sinh sqrt tan tanh tgamma trunc
abort atexit atof atoi atol calloc div exit free getenv labs malloc qsort rand realloc srand
system memcpy memmove memset memcmp strcmp strcpy strlen strncpy printf fprintf sprintf
snprintf puts fputs scanf sscanf fopen fclose fread fwrite assert errno main NULL EOF
""".split())
RESERVED_PREFIXES = ("casadi_",)


def name_problem(name) -> str | None:
    """Why ``name`` cannot name generated symbols, or ``None``."""
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        return "not letters, digits and '_' with a letter first, at most 63 characters"
    if name in C_KEYWORDS:
        return "a C keyword"
    if name in CXX_KEYWORDS:
        return "a C++ keyword, and the header is for C++ too"
    if name in C_LIBRARY_NAMES:
        return "a name of the C standard library"
    if name.startswith(RESERVED_PREFIXES):
        return "CasADi's own prefix 'casadi_'"
    return None


def check_name(name, what: str = "name") -> str:
    """``name`` if it can name a Function and its C symbols (:func:`name_problem`), else
    :class:`~seds_casadi.core.exceptions.InputError` naming ``what``.

    Parameters
    ----------
    name : str
    what : str
        Where the name came from, for the message (e.g. ``"--name"``).
    """
    problem = name_problem(name)
    if problem is not None:
        raise InputError(f"{what}: expected a C identifier that is no C or C++ keyword or C "
                         f"library name, got {name!r} ({problem})")
    return name
