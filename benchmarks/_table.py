"""A markdown table as the benchmarks print it: a title, a header, a rule, the rows."""


def print_table(title: str, header: list[str], rows: list[str]) -> None:
    """`rows` are finished lines ("| a | b |"); `title` goes above, between blank lines."""
    print(f"\n{title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    print("\n".join(rows))
