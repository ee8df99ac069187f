"""JSON (de)serialisation shared by the dataclass configs of V-A (config.Config) and M (main_config.MainConfig):
a subclass sets KEYS (every key, in file order), ERROR (its exception class) and LABEL (how errors name it), and
defines validate()."""
import copy
import json
from dataclasses import asdict


class JsonConfig:
    KEYS = ()
    ERROR = ValueError
    LABEL = "config"

    def to_dict(self) -> dict:
        d = asdict(self)
        return {k: d[k] for k in self.KEYS}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), separators=(", ", ": "))

    @classmethod
    def from_dict(cls, d: dict, where: str = "config"):
        if not isinstance(d, dict):
            raise cls.ERROR(f"{cls.LABEL} ({where}): must be a JSON object, got {type(d).__name__}")
        missing = [k for k in cls.KEYS if k not in d]
        if missing:
            raise cls.ERROR(f"{cls.LABEL} ({where}): missing key(s) {', '.join(missing)}")
        unknown = sorted(k for k in d if k not in cls.KEYS)
        if unknown:
            raise cls.ERROR(f"{cls.LABEL} ({where}): unknown key(s) {', '.join(unknown)}")
        c = cls(**{k: copy.deepcopy(d[k]) for k in cls.KEYS})
        try:
            c.validate()
        except cls.ERROR as e:
            raise cls.ERROR(f"{e} ({where})") from None
        return c

    @classmethod
    def from_json(cls, text: str, where: str = "config"):
        try:
            d = json.loads(text)
        except json.JSONDecodeError as e:
            raise cls.ERROR(f"{cls.LABEL} ({where}): invalid JSON: {e}") from None
        return cls.from_dict(d, where)

    def replace(self, **kw):
        d = self.to_dict()
        for k in kw:
            if k not in self.KEYS:
                raise self.ERROR(f"{self.LABEL}: unknown key {k}")
        d.update(copy.deepcopy(kw))
        return type(self)(**d)
