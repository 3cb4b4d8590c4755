//! Dusty tread, wet road patches and stones in the groove (issue 5, item 5).
