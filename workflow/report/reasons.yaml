# Reasons found for claims that do not hold, shown in docs/results.md next to the failing row.
# Key: a claim id ("C6") or an id and its subject as in the claims table ("C3 cube → ball").
# Write what was measured to find the cause; the numbers themselves come from the table.
{}
