//! HARI itself (§2–§4), generic over the execution POMDP: nothing here knows about houses.
