#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Validates JSON files against a JSON Schema (draft 2020-12).

usage: validate_json_schema.py SCHEMA FILE...

Prints one line per file:
  VALID <file>
  INVALID <file>: <first error>
  NOTJSON <file>: <reason>     (not strict JSON: bad UTF-8, NaN, syntax error, too deep)
Exits 0 when every file is valid, 1 when any is not, 2 on a usage error or a bad schema, and 3
when python3-jsonschema is not installed. tests/test_job.cpp and tests/test_config.cpp run it
once for a whole table of files.
"""
import json
import sys


def load_strict(path):
    with open(path, "rb") as f:
        data = f.read()
    text = data.decode("utf-8")  # strict: invalid UTF-8 is not JSON

    def no_constant(name):
        raise ValueError(f"{name} is not JSON")

    return json.loads(text, parse_constant=no_constant)


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    try:
        import jsonschema
    except ImportError:
        print("python3-jsonschema is not installed: apt-get install python3-jsonschema "
              "(it is listed in scripts/build-packages.txt)", file=sys.stderr)
        return 3
    try:
        schema = load_strict(argv[1])
        validator_class = jsonschema.validators.validator_for(schema)
        validator_class.check_schema(schema)
        validator = validator_class(schema)
    except Exception as e:  # noqa: BLE001 - any failure here is a bad schema
        print(f"bad schema {argv[1]}: {e}", file=sys.stderr)
        return 2
    all_valid = True
    for path in argv[2:]:
        try:
            instance = load_strict(path)
        except (ValueError, UnicodeDecodeError, RecursionError) as e:
            print(f"NOTJSON {path}: {str(e).splitlines()[0] if str(e) else type(e).__name__}")
            all_valid = False
            continue
        try:
            error = jsonschema.exceptions.best_match(validator.iter_errors(instance))
        except RecursionError:
            print(f"INVALID {path}: nested too deeply to validate")
            all_valid = False
            continue
        if error is None:
            print(f"VALID {path}")
        else:
            where = "/".join(str(p) for p in error.absolute_path) or "(top level)"
            print(f"INVALID {path}: {where}: {error.message[:300]}".replace("\n", " "))
            all_valid = False
    return 0 if all_valid else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
