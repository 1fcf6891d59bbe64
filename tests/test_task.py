"""What the searcher is told: the target's description and the tag database, and the
items file a real rig's database is read from."""

import pytest

from fusebot.task import TaggedItem, TargetDescription, read_tag_database
from fusebot.validation import InputError

BOOK = 'epc = "E2801160600002054CC2A2F1"\nname = "book"\ndims_m = [0.2, 0.15, 0.03]\n'


def test_an_items_file_reads_as_the_database_it_lists(tmp_path):
    path = tmp_path / "items.toml"
    path.write_text(f"[[item]]\n{BOOK}[[item]]\nepc = \"ab12\"\nname = \"mug\"\n"
                    "dims_m = [0.08, 0.08, 0.1]\n")
    database = read_tag_database(path)
    assert len(database) == 2 and "AB12" in database  # as the reader reports it
    assert database.get("E2801160600002054CC2A2F1") == TaggedItem(
        "E2801160600002054CC2A2F1", "book", (0.2, 0.15, 0.03))


@pytest.mark.parametrize(("text", "field"), [
    (BOOK.replace("[0.2, 0.15, 0.03]", "[0.2, 0.15]"), "item[0].dims_m[2]: Field required"),
    (BOOK.replace("0.03]", "-0.03]"), "item[0].dims_m: expected 3 positive sizes"),
    (BOOK.replace("0.03]", "nan]"), "item[0].dims_m[2]"),
    (BOOK.replace("E280", "G280"), "item[0].epc: not hex digits"),
    (BOOK.replace('name = "book"\n', ""), "item[0].name: Field required"),
    (BOOK + "colour = \"red\"\n", "item[0].colour: unknown field"),
    (BOOK + "[[item]]\n" + BOOK.lower(), "item[1].epc: E2801160600002054CC2A2F1 is item[0]'s"),
])
def test_a_bad_items_file_is_one_line_naming_the_item_and_field(tmp_path, text, field):
    path = tmp_path / "items.toml"
    path.write_text("[[item]]\n" + text)
    with pytest.raises(InputError) as refused:
        read_tag_database(path)
    message = str(refused.value)
    assert "\n" not in message and field in message, message


def test_an_epc_is_hex_digits_kept_in_upper_case_as_the_reader_reports_it():
    assert TargetDescription((0.1,) * 3, "e2ab").epc == "E2AB"
    assert TaggedItem("e2ab", "mug", (0.1,) * 3).epc == "E2AB"
    with pytest.raises(InputError, match="epc: not hex digits"):
        TargetDescription((0.1,) * 3, "E28G")


def test_sizes_that_are_not_three_positive_numbers_are_refused_by_name():
    with pytest.raises(InputError, match="dims_m of AB12"):
        TaggedItem("AB12", "mug", (0.1, 0.0, 0.1))
    with pytest.raises(InputError, match="dims_m"):
        TargetDescription((0.1, float("inf"), 0.1))
