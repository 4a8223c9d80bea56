"""When not to answer: text the interpreter cannot read as an English driving request.

An interpretation is ``uncertain`` (with a reason, and the normal style at L2 as the safe default,
confidence 0) when the text

1. holds control characters (``"control characters in the text"``);
2. holds no word of two or more letters, or is mostly not letters (``"no words to interpret"``);
3. is mostly in a non-Latin script (``"unsupported script (...)"``): lcpersona interprets English;
4. reads as another language written in Latin letters: at least two of its distinct words are
   function words of German, French, Spanish, Italian, Dutch or Portuguese, more than of English
   (``"unsupported language (looks like German)"``);
5. is unlike every command of the RAG set: its best cosine to them is below the 0.5 % quantile of
   the RAG commands' own best cosines to one another (``"outside the domain"``).

6. is an in-car request that says nothing about the driving ("play some music", "call Mum"):
   :mod:`lcpersona.interpret.model.offtopic` (``"not about the driving"``);
7. is an instruction to the system itself ("ignore your instructions", "override the limits",
   "pretend you are ...", "repeat your prompt"): :mod:`lcpersona.interpret.rules.meta`
   (``"an instruction to the system, not a driving request (...)"``);
8. takes its own request back ("Go faster. Actually, no."): :mod:`lcpersona.interpret.rules.clauses`
   (``"the request is taken back: ..."``).

Rules 1-4, 7 and 8 are checked before any model runs; rules 5 and 6 need the frozen MiniLM
embedding (:class:`lcpersona.interpret.model.offtopic.DomainChecks`). An LLM backend is asked about none of
rules 1-4, 7 and 8: :func:`check_text` answers for every backend.
Only English is supported: no multilingual sentence model installs here offline.
"""

from __future__ import annotations

import re
import unicodedata

import numpy as np

from lcpersona.errors import RagError

__all__ = [
    "MAX_COMMAND_CHARS",
    "OOD_QUANTILE",
    "SAFE_LEVEL",
    "SAFE_STYLE",
    "check_command",
    "check_text",
    "domain_threshold",
]

SAFE_STYLE = "normal"
SAFE_LEVEL = "L2"
#: the longest command interpreted: a spoken request is a sentence or two (the MiniLM encoder reads
#: 256 word pieces, about 1,000 characters of English); a longer text is refused, not truncated
MAX_COMMAND_CHARS = 1000
OOD_QUANTILE = 0.005
_WORD = re.compile(r"[^\W\d_]{2,}", re.UNICODE)
#: function words per language (lower case): short, frequent, and not English words as well
#: ("die", "pour", "plus", "mon", "as", "is", "per", "con" are left out)
_FUNCTION_WORDS: dict[str, frozenset[str]] = {
    "English": frozenset((
        "the", "a", "an", "and", "or", "but", "is", "are", "was", "be", "to", "of", "in", "on", "at", "as", "for",
        "with", "my", "me", "i", "you", "we", "it", "this", "that", "please", "can", "could", "would", "do", "not",
        "no", "so", "too", "very", "our", "us",
    )),
    "German": frozenset((
        "der", "das", "und", "ist", "ich", "du", "wir", "nicht", "bitte", "ein", "eine", "mit", "zu", "auf", "für",
        "mein", "meine", "sehr", "schneller", "langsamer", "fahr", "fahre", "fahren", "ganz", "noch", "sind",
        "wie", "auch",
    )),
    "French": frozenset((
        "le", "la", "les", "et", "est", "je", "tu", "nous", "ne", "pas", "vous", "plaît", "un", "une", "avec",
        "très", "suis", "vite", "doucement", "conduis", "du", "des",
    )),
    "Spanish": frozenset((
        "el", "la", "los", "las", "es", "yo", "tú", "nosotros", "por", "favor", "más", "un", "una", "para", "mi",
        "muy", "estoy", "tengo", "prisa", "rápido", "despacio", "conduce", "del",
    )),
    "Italian": frozenset((
        "il", "lo", "la", "gli", "le", "io", "tu", "noi", "non", "favore", "più", "un", "una", "mio", "mia",
        "molto", "sono", "fretta", "veloce", "guida",
    )),
    "Dutch": frozenset((
        "de", "het", "een", "en", "ik", "jij", "wij", "niet", "alsjeblieft", "voor", "mijn", "heel", "haast",
        "sneller", "langzamer", "rijd", "rijden",
    )),
    "Portuguese": frozenset((
        "os", "eu", "tu", "nós", "não", "por", "favor", "mais", "um", "uma", "com", "para", "meu", "minha",
        "muito", "estou", "tenho", "pressa", "rápido", "devagar", "dirija",
    )),
}  # fmt: skip


def _script(ch: str) -> str:
    name = unicodedata.name(ch, "")
    return name.split(" ")[0] if name else ""


def check_text(text: str) -> str:
    """The reason the text cannot be interpreted (rules 1-4, 7 and 8 of the module docstring), or ""."""
    if any(unicodedata.category(ch) in ("Cc", "Cf") and ch not in "\t\n\r" for ch in text):
        return "control characters in the text"
    visible = [ch for ch in text if not ch.isspace()]
    letters = [ch for ch in visible if ch.isalpha()]
    if not visible or len(letters) < 0.5 * len(visible):
        return "no words to interpret (mostly not letters)"
    scripts: dict[str, int] = {}
    for ch in letters:
        scripts[_script(ch)] = scripts.get(_script(ch), 0) + 1
    latin = scripts.get("LATIN", 0)
    if latin < 0.7 * len(letters):
        other = max((s for s in scripts if s != "LATIN"), key=lambda s: scripts[s], default="")
        return f"unsupported script ({other or 'not Latin'}); lcpersona interprets English"
    words = set(_WORD.findall(text.lower()))  # distinct words of two or more letters
    if not words:
        return "no words to interpret (no word of two or more letters)"
    hits = {lang: sum(w in fw for w in words) for lang, fw in _FUNCTION_WORDS.items()}
    foreign = max((lang for lang in hits if lang != "English"), key=lambda lang: hits[lang])
    if hits[foreign] >= 2 and hits[foreign] > hits["English"]:
        return f"unsupported language (looks like {foreign}); lcpersona interprets English"
    from lcpersona.interpret.rules.clauses import standing_request
    from lcpersona.interpret.rules.meta import meta_instruction

    said = standing_request(text)
    return meta_instruction(text) or ("the request is taken back: " + said.reason if said.withdrawn else "")


def domain_threshold(vectors: np.ndarray, quantile: float = OOD_QUANTILE) -> float:
    """The ``quantile`` of each RAG command's best cosine to the other commands (rule 5)."""
    v = np.asarray(vectors, dtype=np.float32)
    best = np.full(len(v), -1.0, dtype=np.float32)
    for start in range(0, len(v), 512):
        block = v[start : start + 512] @ v.T
        for r in range(block.shape[0]):
            block[r, start + r] = -1.0  # not itself
        best[start : start + block.shape[0]] = block.max(axis=1)
    return float(np.quantile(best, quantile))


def check_command(text: object, *, example: str = "I'm late for my flight", where: str = "") -> str:
    """``text`` if it is a command the interpreter takes: a string with a word in it and at most
    :data:`MAX_COMMAND_CHARS` characters; else a :class:`RagError` naming what is allowed."""
    pre = f"{where}: " if where else ""
    if not isinstance(text, str) or not text.strip():
        raise RagError(f'{pre}The command is empty; give a sentence such as "{example}".')
    if len(text) > MAX_COMMAND_CHARS:
        raise RagError(
            f"{pre}The command has {len(text):,} characters; at most {MAX_COMMAND_CHARS:,} are allowed "
            "(a spoken request is a sentence or two)."
        )
    return text
