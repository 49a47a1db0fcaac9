"""The paper's 15 goal categories and their AI2-THOR objectType spellings.

AI2-THOR has no banana; the embedded simulator keeps the paper's category under the name
"Banana" so that every category can be placed. The other fourteen use iTHOR's objectType.
"""

from __future__ import annotations

from typing import Final

# paper category -> objectType
CATEGORY_TO_TYPE: Final[dict[str, str]] = {
    "apple": "Apple",
    "banana": "Banana",
    "bread": "Bread",
    "cup": "Cup",
    "laptop": "Laptop",
    "book": "Book",
    "remote": "RemoteControl",
    "pillow": "Pillow",
    "bottle": "Bottle",
    "bowl": "Bowl",
    "cellphone": "CellPhone",
    "fork": "Fork",
    "knife": "Knife",
    "spoon": "Spoon",
    "teddy bear": "TeddyBear",
}
TYPE_TO_CATEGORY: Final[dict[str, str]] = {t: c for c, t in CATEGORY_TO_TYPE.items()}
OBJECT_TYPES: Final[tuple[str, ...]] = tuple(CATEGORY_TO_TYPE.values())
# The furniture and fixtures of the embedded layouts (services/sim/layouts.py), iTHOR spellings:
# what a belief may hold besides the goal categories (the planner's map of seen furniture).
FIXTURE_TYPES: Final[tuple[str, ...]] = (
    "CounterTop",
    "StoveBurner",
    "Fridge",
    "Bathtub",
    "Toilet",
    "Dresser",
    "DiningTable",
    "Chair",
    "Stool",
    "Sofa",
    "ArmChair",
    "Bed",
    "CoffeeTable",
    "SideTable",
    "Desk",
    "ShelvingUnit",
    "TVStand",
    "Ottoman",
    "HousePlant",
    "GarbageCan",
    "LaundryHamper",
    "DogBed",
    "FloorLamp",
)
# Types that exist in the embedded simulator but not in iTHOR's object list.
NOT_IN_AI2THOR: Final[frozenset[str]] = frozenset({"Banana"})


def object_type(name: str) -> str:
    """Accept a paper category ("teddy bear") or an objectType ("TeddyBear")."""
    if name in TYPE_TO_CATEGORY:
        return name
    key = name.strip().lower()
    if key in CATEGORY_TO_TYPE:
        return CATEGORY_TO_TYPE[key]
    valid = ", ".join(OBJECT_TYPES)
    # The value itself is not repeated: it is the caller's, and may be anything.
    raise ValueError(f"unknown object category; valid: {valid} (or their paper names)")


def believed_type(name: str) -> str:
    """A goal category (as `object_type`) or a fixture's objectType ("Sofa")."""
    if name in FIXTURE_TYPES:
        return name
    try:
        return object_type(name)
    except ValueError:
        valid = ", ".join((*OBJECT_TYPES, *FIXTURE_TYPES))
        raise ValueError(f"unknown object type; valid: {valid} (or their paper names)") from None
